// Filling and viewing the C structs idlc generates, without silent truncation: bounded
// strings are char[N+1] arrays (a too-long string is refused here, since dds_write cannot
// see it), and sequences are {_maximum, _length, _buffer, _release} (a too-long sequence
// is refused by dds_write with DDS_RETCODE_BAD_PARAMETER).
#pragma once

#include <cstring>
#include <span>
#include <string>
#include <string_view>

#include "dds/status.h"

namespace lvt::dds {

// Copies src into an IDL bounded string field (char[N], N = bound + 1).
template <size_t N>
Status SetString(char (&dst)[N], std::string_view src) {
  if (src.size() > N - 1) {
    dst[0] = '\0';
    return Status::Error(DDS_RETCODE_BAD_PARAMETER,
                         "string of " + std::to_string(src.size()) +
                             " chars exceeds its IDL bound " + std::to_string(N - 1) + ": \"" +
                             std::string(src.substr(0, 40)) + "\"");
  }
  std::memcpy(dst, src.data(), src.size());
  dst[src.size()] = '\0';
  return Status::Ok();
}

template <size_t N>
std::string_view GetString(const char (&src)[N]) {
  return std::string_view(src, strnlen(src, N));
}

// Points an IDL sequence at caller-owned elements for one write: no copy, and _release =
// false so Cyclone never frees them. The elements must outlive the write call.
template <typename Seq, typename E>
void BorrowSequence(Seq& seq, std::span<E> elements) {
  seq._buffer = const_cast<std::remove_const_t<E>*>(elements.data());
  seq._length = static_cast<uint32_t>(elements.size());
  seq._maximum = static_cast<uint32_t>(elements.size());
  seq._release = false;
}

// The elements of a received IDL sequence.
template <typename Seq>
auto ViewSequence(const Seq& seq) {
  using E = std::remove_pointer_t<decltype(seq._buffer)>;
  return std::span<const E>(seq._buffer, seq._length);
}

}  // namespace lvt::dds
