// CRC-32 as MCAP uses it (spec "Chunk", "Data End", "Footer": "CRC32"): the IEEE 802.3 / zlib
// CRC, reflected polynomial 0xEDB88320, initial value and final XOR 0xFFFFFFFF. So
// Crc32("123456789") == 0xCBF43926, the check value of that CRC.
#pragma once

#include <cstdint>
#include <span>

namespace lvt::mcap {

// Running CRC over data given in pieces: Crc32 c; c.Update(a); c.Update(b); c.value() equals
// Crc32Of(a followed by b).
class Crc32 {
 public:
  void Update(std::span<const std::uint8_t> data);
  std::uint32_t value() const { return ~state_; }
  void Reset() { state_ = 0xFFFFFFFFu; }

 private:
  std::uint32_t state_ = 0xFFFFFFFFu;
};

std::uint32_t Crc32Of(std::span<const std::uint8_t> data);

}  // namespace lvt::mcap
