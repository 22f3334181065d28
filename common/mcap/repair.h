// Rewriting a damaged (or intact) MCAP file into a complete one: what `lvt record repair`
// calls. The output has every schema, channel, metadata record and message the Reader can
// recover from the input (reader.h), in the input's order, and a full summary, so it opens
// indexed and without recovery.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "mcap/reader.h"
#include "mcap/status.h"
#include "mcap/writer.h"

namespace lvt::mcap {

struct RepairReport {
  bool input_recovered = false;        // the input was cut off or damaged (Reader::recovered)
  std::uint64_t messages = 0;          // written to the output
  std::uint64_t chunks_skipped = 0;    // damaged chunks of the input, lost
  std::uint64_t messages_skipped = 0;  // malformed or on an unknown channel, lost
  std::uint32_t schemas = 0;
  std::uint32_t channels = 0;
  std::uint32_t metadata = 0;
  // Opening problems then reading problems of the input.
  std::vector<ReadProblem> problems = {};
};

// Reads `in` and writes `out` with `options` (the Header profile is the input's). Schema and
// channel ids are renumbered 1, 2, ... in id order, which keeps the ids of files written by
// lvt::mcap::Writer. Ok when the output is complete, even if the input lost data (see
// *report); an error when `in` cannot be read or is not MCAP, `out` is `in`, or writing fails
// (then the partial output is removed). report may be null.
Status Repair(const std::filesystem::path& in,
              const std::filesystem::path& out,
              RepairReport* report,
              WriterOptions options = {});

}  // namespace lvt::mcap
