#include "mcap/compression.h"

#include <lz4frame.h>
#include <zstd.h>

#include <cstring>

namespace lvt::mcap {

std::string_view CompressionName(Compression compression) {
  switch (compression) {
    case Compression::kNone:
      return "";
    case Compression::kZstd:
      return "zstd";
    case Compression::kLz4:
      return "lz4";
  }
  return "";
}

std::optional<Compression> ParseCompression(std::string_view name) {
  if (name == "none") return Compression::kNone;
  return CompressionFromRecordName(name);
}

std::optional<Compression> CompressionFromRecordName(std::string_view name) {
  if (name.empty()) return Compression::kNone;
  if (name == "zstd") return Compression::kZstd;
  if (name == "lz4") return Compression::kLz4;
  return std::nullopt;
}

// ---- Compressor ----

struct Compressor::Contexts {
  ZSTD_CCtx* zstd = nullptr;
  LZ4F_cctx* lz4 = nullptr;
  ~Contexts() {
    ZSTD_freeCCtx(zstd);
    if (lz4 != nullptr) LZ4F_freeCompressionContext(lz4);
  }
};

Compressor::Compressor(int zstd_level)
    : contexts_(std::make_unique<Contexts>()), zstd_level_(zstd_level) {}

Compressor::~Compressor() = default;

namespace {

std::string CompressLz4(LZ4F_cctx* cctx,
                        std::span<const std::uint8_t> in,
                        std::vector<std::uint8_t>* out) {
  LZ4F_preferences_t prefs;
  std::memset(&prefs, 0, sizeof prefs);
  prefs.frameInfo.contentSize = in.size();  // lets a reader check the size before decoding
  prefs.frameInfo.blockSizeID = LZ4F_max4MB;
  // Compress straight into `out` instead of buffering a block inside the context; this also
  // keeps LZ4F_compressBound near in.size() rather than a whole 4 MB block larger.
  prefs.autoFlush = 1;
  prefs.compressionLevel = 0;  // the fast compressor: the recorder must keep up
  const std::size_t capacity = LZ4F_HEADER_SIZE_MAX + LZ4F_compressBound(in.size(), &prefs);
  out->resize(capacity);
  std::size_t written = LZ4F_compressBegin(cctx, out->data(), capacity, &prefs);
  if (LZ4F_isError(written)) return std::string("lz4: ") + LZ4F_getErrorName(written);
  std::size_t n = LZ4F_compressUpdate(
      cctx, out->data() + written, capacity - written, in.data(), in.size(), nullptr);
  if (LZ4F_isError(n)) return std::string("lz4: ") + LZ4F_getErrorName(n);
  written += n;
  n = LZ4F_compressEnd(cctx, out->data() + written, capacity - written, nullptr);
  if (LZ4F_isError(n)) return std::string("lz4: ") + LZ4F_getErrorName(n);
  out->resize(written + n);
  return {};
}

}  // namespace

std::string Compressor::Compress(Compression compression,
                                 std::span<const std::uint8_t> in,
                                 std::vector<std::uint8_t>* out) {
  switch (compression) {
    case Compression::kNone:
      out->assign(in.begin(), in.end());
      return {};
    case Compression::kZstd: {
      if (contexts_->zstd == nullptr) contexts_->zstd = ZSTD_createCCtx();
      if (contexts_->zstd == nullptr) return "zstd: cannot create a compression context";
      out->resize(ZSTD_compressBound(in.size()));
      const std::size_t n = ZSTD_compressCCtx(
          contexts_->zstd, out->data(), out->size(), in.data(), in.size(), zstd_level_);
      if (ZSTD_isError(n)) return std::string("zstd: ") + ZSTD_getErrorName(n);
      out->resize(n);
      return {};
    }
    case Compression::kLz4: {
      if (contexts_->lz4 == nullptr &&
          LZ4F_isError(LZ4F_createCompressionContext(&contexts_->lz4, LZ4F_VERSION))) {
        contexts_->lz4 = nullptr;
        return "lz4: cannot create a compression context";
      }
      return CompressLz4(contexts_->lz4, in, out);
    }
  }
  return "unknown compression";
}

// ---- Decompressor ----

struct Decompressor::Contexts {
  ZSTD_DCtx* zstd = nullptr;
  LZ4F_dctx* lz4 = nullptr;
  ~Contexts() {
    ZSTD_freeDCtx(zstd);
    if (lz4 != nullptr) LZ4F_freeDecompressionContext(lz4);
  }
};

Decompressor::Decompressor() : contexts_(std::make_unique<Contexts>()) {}

Decompressor::~Decompressor() = default;

std::string Decompressor::Decompress(Compression compression,
                                     std::span<const std::uint8_t> in,
                                     std::uint64_t uncompressed_size,
                                     std::vector<std::uint8_t>* out) {
  if (in.empty() && uncompressed_size == 0) {  // an empty chunk, whatever its compression
    out->clear();
    return {};
  }
  std::uint64_t expansion = 1;
  if (compression == Compression::kZstd) expansion = kZstdMaxExpansion;
  if (compression == Compression::kLz4) expansion = kLz4MaxExpansion;
  // in.size() <= the file size, so the product cannot overflow for any real input; the first
  // test keeps it exact anyway.
  if (uncompressed_size / expansion > in.size()) {
    return "uncompressed_size " + std::to_string(uncompressed_size) + " cannot come from " +
           std::to_string(in.size()) + " compressed bytes";
  }
  if (compression == Compression::kNone) {
    if (in.size() != uncompressed_size) {
      return "uncompressed chunk holds " + std::to_string(in.size()) +
             " bytes but uncompressed_size says " + std::to_string(uncompressed_size);
    }
    out->assign(in.begin(), in.end());
    return {};
  }
  out->resize(static_cast<std::size_t>(uncompressed_size));
  return compression == Compression::kZstd ? DecompressZstd(in, out) : DecompressLz4(in, out);
}

std::string Decompressor::DecompressZstd(std::span<const std::uint8_t> in,
                                         std::vector<std::uint8_t>* out) {
  // The first frame's declared size, when present, must fit: checked before decoding.
  const unsigned long long declared = ZSTD_getFrameContentSize(in.data(), in.size());
  if (declared == ZSTD_CONTENTSIZE_ERROR) return "zstd: not a zstd frame";
  if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared > out->size()) {
    return "zstd: frame declares " + std::to_string(declared) +
           " bytes, more than uncompressed_size";
  }
  if (contexts_->zstd == nullptr) contexts_->zstd = ZSTD_createDCtx();
  if (contexts_->zstd == nullptr) return "zstd: cannot create a decompression context";
  // One-shot decoding into the whole output needs no window buffer inside zstd, so a frame
  // header asking for a huge window cannot make the library allocate it.
  const std::size_t n =
      ZSTD_decompressDCtx(contexts_->zstd, out->data(), out->size(), in.data(), in.size());
  if (ZSTD_isError(n)) return std::string("zstd: ") + ZSTD_getErrorName(n);
  if (n != out->size()) {
    return "zstd: gave " + std::to_string(n) + " bytes, uncompressed_size says " +
           std::to_string(out->size());
  }
  return {};
}

std::string Decompressor::DecompressLz4(std::span<const std::uint8_t> in,
                                        std::vector<std::uint8_t>* out) {
  if (contexts_->lz4 == nullptr &&
      LZ4F_isError(LZ4F_createDecompressionContext(&contexts_->lz4, LZ4F_VERSION))) {
    contexts_->lz4 = nullptr;
    return "lz4: cannot create a decompression context";
  }
  LZ4F_resetDecompressionContext(contexts_->lz4);
  std::size_t produced = 0;
  std::size_t consumed = 0;
  bool frame_complete = false;
  // One or more frames; each call consumes input or produces output, or the data is bad.
  while (consumed < in.size()) {
    std::size_t dst_size = out->size() - produced;
    std::size_t src_size = in.size() - consumed;
    const std::size_t hint = LZ4F_decompress(contexts_->lz4,
                                             out->data() + produced,
                                             &dst_size,
                                             in.data() + consumed,
                                             &src_size,
                                             nullptr);
    if (LZ4F_isError(hint)) return std::string("lz4: ") + LZ4F_getErrorName(hint);
    produced += dst_size;
    consumed += src_size;
    frame_complete = hint == 0;
    if (dst_size == 0 && src_size == 0) {
      return produced == out->size() ? "lz4: more data than uncompressed_size"
                                     : "lz4: decoder made no progress";
    }
  }
  if (!frame_complete) return "lz4: frame cut off";
  if (produced != out->size()) {
    return "lz4: gave " + std::to_string(produced) + " bytes, uncompressed_size says " +
           std::to_string(out->size());
  }
  return {};
}

}  // namespace lvt::mcap
