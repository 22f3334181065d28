#!/usr/bin/env node
// Decodes every message of an LVT MCAP recording with Foxglove's own npm libraries
// (@mcap/core, @foxglove/omgidl-parser, @foxglove/omgidl-serialization) and prints a JSON
// report a C++ test can read with nlohmann::json. See README.md in this folder.
//
// usage: node decode_mcap.mjs FILE.mcap [--out OUT.json] [--max-per-channel N]
//                             [--allow-truncated] [--no-size-check]
// exit:  0 every message of every channel decoded (and the file is complete, unless
//          --allow-truncated), 1 something failed (details in the JSON), 2 usage/file error.

import { open, readFile, writeFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { CdrReader } from "@foxglove/cdr";
import zstd from "@foxglove/wasm-zstd";
import lz4 from "@foxglove/wasm-lz4";

const USAGE =
  "usage: node decode_mcap.mjs FILE.mcap [--out OUT.json] [--max-per-channel N] " +
  "[--allow-truncated] [--no-size-check]";
const MAX_ERRORS_PER_CHANNEL = 10;
const MCAP_MAGIC = Buffer.from([0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a]); // "\x89MCAP0\r\n"

class UsageError extends Error {}

function parseArgs(argv) {
  const args = { file: undefined, out: undefined, maxPerChannel: 20, allowTruncated: false, sizeCheck: true };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    const value = () => {
      if (i + 1 >= argv.length) throw new UsageError(`${a} needs a value`);
      return argv[++i];
    };
    if (a === "--out") args.out = value();
    else if (a === "--max-per-channel") {
      const v = value();
      if (!/^\d+$/.test(v)) throw new UsageError(`--max-per-channel needs a non-negative integer, got "${v}"`);
      args.maxPerChannel = Number(v);
    } else if (a === "--allow-truncated") args.allowTruncated = true;
    else if (a === "--no-size-check") args.sizeCheck = false;
    else if (a === "-h" || a === "--help") throw new UsageError("");
    else if (a.startsWith("--")) throw new UsageError(`unknown option ${a}`);
    else if (args.file === undefined) args.file = a;
    else throw new UsageError(`unexpected argument ${a}`);
  }
  if (args.file === undefined) throw new UsageError("missing FILE.mcap");
  return args;
}

async function loadDecompressHandlers() {
  await Promise.all([zstd.isLoaded, lz4.isLoaded]);
  return {
    zstd: (buffer, decompressedSize) => new Uint8Array(zstd.decompress(buffer, Number(decompressedSize))),
    lz4: (buffer, decompressedSize) => new Uint8Array(lz4(buffer, Number(decompressedSize))),
  };
}

// ---------------------------------------------------------------------------------------
// JSON conversion: bigint -> decimal string, typed arrays -> plain arrays, non-finite
// floats -> "NaN" / "Infinity" / "-Infinity" (JSON has no literal for them).
function toJsonValue(v) {
  if (typeof v === "bigint") return v.toString();
  if (typeof v === "number") return Number.isFinite(v) ? v : String(v);
  if (v === null || typeof v !== "object") return v;
  if (ArrayBuffer.isView(v)) return Array.from(v, toJsonValue);
  if (Array.isArray(v)) return v.map(toJsonValue);
  if (v instanceof Map) return Object.fromEntries([...v].map(([k, x]) => [String(k), toJsonValue(x)]));
  const o = {};
  for (const [k, x] of Object.entries(v)) o[k] = toJsonValue(x);
  return o;
}

const ENCAPSULATION_NAMES = {
  0x00: "CDR_BE", 0x01: "CDR_LE", 0x02: "PL_CDR_BE", 0x03: "PL_CDR_LE",
  0x06: "CDR2_BE", 0x07: "CDR2_LE", 0x08: "D_CDR2_BE", 0x09: "D_CDR2_LE",
  0x0a: "PL_CDR2_BE", 0x0b: "PL_CDR2_LE",
};
function encapsulationName(data) {
  if (data.byteLength < 4) return "SHORT";
  const id = (data[0] << 8) | data[1];
  return ENCAPSULATION_NAMES[id] ?? `0x${id.toString(16).padStart(4, "0")}`;
}

// The root type of a channel is the schema name exactly as parseIDL spells it
// ("lvt::CameraFrame"): Foxglove passes schema.name unchanged to MessageReader, so a name it
// would not find is an error here too. A near match is only offered as a hint.
function rootNameHint(schemaName, definitions) {
  const names = definitions.filter((d) => d.aggregatedKind !== "module").map((d) => d.name);
  const tail = schemaName.replace(/^::/, "").split(/::|\/|\./).pop();
  const near = names.filter((n) => n === tail || n.endsWith(`::${tail}`));
  return near.length > 0 ? `did you mean "${near.join('" or "')}"?` : `types: ${names.join(", ")}`;
}

// ---------------------------------------------------------------------------------------
class ChannelState {
  constructor(channel, schema, opts) {
    this.channel = channel;
    this.schema = schema;
    this.opts = opts;
    this.messageCount = 0;
    this.decodedCount = 0;
    this.errors = [];
    this.errorCount = 0;
    this.encapsulations = {};
    this.first = [];
    this.last = [];
    this.reader = undefined;
    this.rootName = undefined;
    this.setupError = undefined;
    this.#setup();
  }

  #setup() {
    const { channel, schema } = this;
    if (schema == undefined) {
      this.setupError = `channel ${channel.topic}: no schema (schema id ${channel.schemaId})`;
      return;
    }
    if (schema.encoding !== "omgidl") {
      this.setupError = `channel ${channel.topic}: schema encoding is "${schema.encoding}", expected "omgidl"`;
      return;
    }
    if (channel.messageEncoding !== "cdr") {
      this.setupError = `channel ${channel.topic}: message encoding is "${channel.messageEncoding}", expected "cdr"`;
      return;
    }
    let definitions;
    try {
      definitions = parseIDL(new TextDecoder().decode(schema.data));
    } catch (e) {
      this.setupError = `channel ${channel.topic}: parseIDL failed for schema ${schema.name}: ${errText(e)}`;
      return;
    }
    if (!definitions.some((d) => d.name === schema.name && d.aggregatedKind !== "module")) {
      this.setupError =
        `channel ${channel.topic}: schema name "${schema.name}" is not a type of its schema text ` +
        `(${rootNameHint(schema.name, definitions)})`;
      return;
    }
    this.rootName = schema.name;
    try {
      this.reader = new MessageReader(this.rootName, definitions);
    } catch (e) {
      this.setupError = `channel ${channel.topic}: MessageReader(${this.rootName}) failed: ${errText(e)}`;
    }
  }

  addError(text) {
    this.errorCount++;
    if (this.errors.length < MAX_ERRORS_PER_CHANNEL) this.errors.push(text);
  }

  // Bytes MessageReader consumed, through the same (internal) path readMessage takes, to spot
  // a schema that "decodes" the wrong layout. undefined when that internal API is absent.
  #consumedBytes(data) {
    const r = this.reader;
    if (typeof r.readAggregatedType !== "function") return undefined;
    const cdr = new CdrReader(data);
    r.readAggregatedType(r.rootDefinition, cdr, {
      usesDelimiterHeader: cdr.usesDelimiterHeader,
      usesMemberHeader: cdr.usesMemberHeader,
    });
    return cdr.offset;
  }

  add(message) {
    const index = this.messageCount++;
    const kind = encapsulationName(message.data);
    this.encapsulations[kind] = (this.encapsulations[kind] ?? 0) + 1;
    const where = `message #${index} (sequence ${message.sequence}, log_time ${message.logTime})`;
    if (this.reader == undefined) return; // counted as failed; setupError is reported once
    let value;
    try {
      value = this.reader.readMessage(message.data);
    } catch (e) {
      this.addError(`${where}: ${kind} ${message.data.byteLength} bytes: ${errText(e)}`);
      return;
    }
    if (this.opts.sizeCheck) {
      try {
        const consumed = this.#consumedBytes(message.data);
        // The writer pads the sample to a multiple of 4 and says how many bytes it added in
        // the low 2 bits of the encapsulation options (XTypes 1.3 7.6.3.1.2; Cyclone DDS does).
        // Anything else left over means the schema describes less data than was written.
        const padding = message.data[3] & 0x3;
        const left = consumed == undefined ? undefined : message.data.byteLength - consumed;
        if (left != undefined && left !== padding) {
          this.addError(
            `${where}: ${kind}: schema ${this.rootName} consumed ${consumed} of ${message.data.byteLength} bytes ` +
              `(${left} left over, header announces ${padding} padding): schema text does not match the serialized data`,
          );
          return;
        }
      } catch (e) {
        this.addError(`${where}: size check failed: ${errText(e)}`);
        return;
      }
    }
    this.decodedCount++;
    const n = this.opts.maxPerChannel;
    if (n === 0) return;
    const sample = {
      index,
      log_time_ns: message.logTime.toString(),
      publish_time_ns: message.publishTime.toString(),
      sequence: message.sequence,
      value,
    };
    if (this.first.length < n) this.first.push(sample);
    else {
      this.last.push(sample);
      if (this.last.length > n) this.last.shift();
    }
  }

  report(summaryCount) {
    const channelErrors = [];
    if (this.setupError) channelErrors.push(this.setupError);
    if (summaryCount != undefined && summaryCount !== BigInt(this.messageCount)) {
      channelErrors.push(
        `channel ${this.channel.topic}: summary statistics say ${summaryCount} messages, ${this.messageCount} were read`,
      );
    }
    const errors = [...channelErrors, ...this.errors].slice(0, MAX_ERRORS_PER_CHANNEL);
    return {
      ok: channelErrors.length === 0 && this.errorCount === 0 && this.decodedCount === this.messageCount,
      channel_id: this.channel.id,
      topic: this.channel.topic,
      schema_name: this.schema?.name ?? null,
      schema_encoding: this.schema?.encoding ?? null,
      message_encoding: this.channel.messageEncoding,
      message_count: this.messageCount,
      summary_message_count: summaryCount == undefined ? null : summaryCount.toString(),
      decoded_count: this.decodedCount,
      failed_count: this.messageCount - this.decodedCount,
      error_count: channelErrors.length + this.errorCount,
      encapsulation_kinds: this.encapsulations,
      errors,
      samples: toJsonValue([...this.first, ...this.last]),
    };
  }
}

function errText(e) {
  return e instanceof Error ? `${e.name === "Error" ? "" : `${e.name}: `}${e.message}` : String(e);
}

// ---------------------------------------------------------------------------------------
async function readIndexed(fileHandle, decompressHandlers, opts, result) {
  const reader = await McapIndexedReader.Initialize({
    readable: new FileHandleReadable(fileHandle),
    decompressHandlers,
  });
  // A file whose messages are not in chunks has nothing for the indexed reader to find.
  const statsCount = reader.statistics?.messageCount;
  if (reader.chunkIndexes.length === 0 && (statsCount == undefined || statsCount > 0n)) {
    throw new Error("summary has no chunk indexes (unchunked file)");
  }
  result.reader = "indexed";
  const states = new Map();
  for (const channel of reader.channelsById.values()) {
    states.set(channel.id, new ChannelState(channel, reader.schemasById.get(channel.schemaId), opts));
  }
  try {
    for await (const message of reader.readMessages({ validateCrcs: true })) {
      const state = states.get(message.channelId);
      if (state == undefined) {
        result.errors.push(`message on unknown channel id ${message.channelId} (log_time ${message.logTime})`);
        result.orphan_messages++;
        continue;
      }
      state.add(message);
    }
  } catch (e) {
    // e.g. a chunk CRC mismatch: report what was read before it
    result.errors.push(`indexed reader stopped: ${errText(e)}`);
  }
  const counts = reader.statistics?.channelMessageCounts;
  return [...states.values()].map((s) => s.report(counts ? counts.get(s.channel.id) ?? 0n : undefined));
}

async function readStream(file, decompressHandlers, opts, result) {
  result.reader = "stream";
  const bytes = await readFile(file);
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(bytes);
  const schemas = new Map();
  const states = new Map();
  let statistics;
  try {
    for (let record; (record = stream.nextRecord()); ) {
      switch (record.type) {
        case "Schema":
          schemas.set(record.id, record);
          break;
        case "Channel":
          if (!states.has(record.id)) states.set(record.id, new ChannelState(record, schemas.get(record.schemaId), opts));
          break;
        case "Message": {
          const state = states.get(record.channelId);
          if (state == undefined) {
            result.errors.push(`message on unknown channel id ${record.channelId} (log_time ${record.logTime})`);
            result.orphan_messages++;
          } else state.add(record);
          break;
        }
        case "Statistics":
          statistics = record;
          break;
        default:
          break;
      }
    }
    if (!stream.done()) {
      result.truncated = true;
      result.errors.push(`file ends before its footer (${stream.bytesRemaining()} bytes of an incomplete record at the end)`);
    }
  } catch (e) {
    // Unreadable past this point (a cut that left garbage, or corrupt data): the messages
    // before it are reported; --allow-truncated does not excuse this case.
    result.truncated = true;
    result.errors.push(`stream reader stopped: ${errText(e)}`);
  }
  const counts = statistics?.channelMessageCounts;
  return [...states.values()].map((s) => s.report(counts ? counts.get(s.channel.id) ?? 0n : undefined));
}

// ---------------------------------------------------------------------------------------
async function main() {
  let args;
  try {
    args = parseArgs(process.argv.slice(2));
  } catch (e) {
    if (e instanceof UsageError) {
      if (e.message) process.stderr.write(`decode_mcap: ${e.message}\n`);
      process.stderr.write(`${USAGE}\n`);
      return 2;
    }
    throw e;
  }

  let fileHandle;
  try {
    fileHandle = await open(args.file, "r");
    const st = await fileHandle.stat();
    if (!st.isFile()) throw new Error("not a regular file");
  } catch (e) {
    await fileHandle?.close();
    process.stderr.write(`decode_mcap: cannot open ${args.file}: ${e.message}\n`);
    return 2;
  }
  const head = Buffer.alloc(MCAP_MAGIC.length);
  const { bytesRead } = await fileHandle.read(head, 0, head.length, 0);
  if (bytesRead < head.length || !head.equals(MCAP_MAGIC)) {
    await fileHandle.close();
    process.stderr.write(`decode_mcap: ${args.file}: not an MCAP file (no MCAP magic at the start)\n`);
    return 2;
  }

  const decompressHandlers = await loadDecompressHandlers();
  const result = {
    ok: false,
    file: args.file,
    reader: undefined,
    index_error: null,
    truncated: false,
    errors: [],
    orphan_messages: 0,
    channels: [],
    total_messages: 0,
    total_decoded: 0,
  };

  try {
    try {
      result.channels = await readIndexed(fileHandle, decompressHandlers, args, result);
    } catch (e) {
      if (result.reader === "indexed") throw e;
      // No usable summary (no footer, not indexed, unchunked): read the whole file in order.
      result.index_error = errText(e);
      result.errors = [];
      result.orphan_messages = 0;
      result.channels = await readStream(args.file, decompressHandlers, args, result);
    }
  } catch (e) {
    result.errors.push(`${result.reader ?? "reader"} failed: ${errText(e)}`);
  } finally {
    await fileHandle.close();
  }

  result.total_messages = result.channels.reduce((a, c) => a + c.message_count, 0) + result.orphan_messages;
  result.total_decoded = result.channels.reduce((a, c) => a + c.decoded_count, 0);
  result.ok =
    result.errors.filter((e) => !(result.truncated && args.allowTruncated && isTruncationError(e))).length === 0 &&
    result.channels.every((c) => c.ok) &&
    result.total_decoded === result.total_messages &&
    (!result.truncated || args.allowTruncated);

  const text = `${JSON.stringify(result, null, 1)}\n`;
  if (args.out) {
    try {
      await writeFile(args.out, text);
    } catch (e) {
      process.stderr.write(`decode_mcap: cannot write ${args.out}: ${e.message}\n`);
      return 2;
    }
  } else {
    process.stdout.write(text);
  }
  if (!result.ok) {
    process.stderr.write(
      `decode_mcap: ${args.file}: ${result.total_decoded} of ${result.total_messages} messages decoded` +
        `${result.truncated ? ", file truncated" : ""}; see the JSON errors\n`,
    );
  }
  return result.ok ? 0 : 1;
}

function isTruncationError(e) {
  return e.startsWith("file ends before its footer");
}

process.exitCode = await main().catch((e) => {
  process.stderr.write(`decode_mcap: internal error: ${e?.stack ?? e}\n`);
  return 2;
});
