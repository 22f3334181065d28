// Chunk compression (spec "Chunk" and registry "Compression formats"): zstd frames and LZ4
// frames (the LZ4 frame format, not raw blocks). One Compressor per writer and one
// Decompressor per read pass keep the library contexts between chunks, so the steady state
// allocates nothing.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mcap/format.h"

namespace lvt::mcap {

// The most uncompressed bytes one compressed byte can give, with a margin of 2: zstd's densest
// block (RLE: 3-byte header + 1 byte for up to 128 KiB) gives 32768 (measured: 32696 for
// 256 MiB of zeros); an LZ4 match grows by 255 bytes per extra byte (measured: 254.8). A Chunk
// claiming more is refused before anything is allocated for it.
inline constexpr std::uint64_t kZstdMaxExpansion = 2 * 32768;
inline constexpr std::uint64_t kLz4MaxExpansion = 2 * 256;

class Compressor {
 public:
  explicit Compressor(int zstd_level);
  ~Compressor();
  Compressor(const Compressor&) = delete;
  Compressor& operator=(const Compressor&) = delete;

  // Replaces *out with `in` compressed (a copy for kNone). Returns "" or what failed.
  std::string Compress(Compression compression,
                       std::span<const std::uint8_t> in,
                       std::vector<std::uint8_t>* out);

 private:
  struct Contexts;
  std::unique_ptr<Contexts> contexts_;
  int zstd_level_ = 1;
};

class Decompressor {
 public:
  Decompressor();
  ~Decompressor();
  Decompressor(const Decompressor&) = delete;
  Decompressor& operator=(const Decompressor&) = delete;

  // Replaces *out with `in` decompressed, which must give exactly `uncompressed_size` bytes.
  // Returns "" or what is wrong (bad data, size mismatch, a size the input cannot give); never
  // allocates more than `uncompressed_size`, which the caller bounds. kNone is a copy.
  std::string Decompress(Compression compression,
                         std::span<const std::uint8_t> in,
                         std::uint64_t uncompressed_size,
                         std::vector<std::uint8_t>* out);

 private:
  std::string DecompressZstd(std::span<const std::uint8_t> in, std::vector<std::uint8_t>* out);
  std::string DecompressLz4(std::span<const std::uint8_t> in, std::vector<std::uint8_t>* out);

  struct Contexts;
  std::unique_ptr<Contexts> contexts_;
};

}  // namespace lvt::mcap
