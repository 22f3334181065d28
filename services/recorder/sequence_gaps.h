// Samples missing by a topic's own counter. Cyclone 0.10 does not report a sample that a
// reliable reader will never get (the writer's history no longer held it when it was asked
// for again: a GAP) as SAMPLE_LOST, so the recorder also watches the counters the topics
// carry, +1 per sample and per key (EncoderSample.seq, CameraRaw.frame_seq, ...): a jump
// larger than one is a loss on the wire, or samples the writer never wrote; either way the
// recording does not have them, and says so. A counter that goes back is a restarted writer.
#pragma once

#include <cstdint>
#include <cstring>
#include <map>
#include <optional>
#include <span>
#include <vector>

#include "dds/cdr.h"

namespace lvt::recorder {

class SequenceGaps {
 public:
  // The byte offsets of T's key (or none) and counter in its CDR, found by encoding a probe
  // sample with recognisable values, so they follow the IDL instead of being written down
  // here. nullopt when the probe's values are not found (the field layout changed).
  template <typename T, typename Key, typename Counter>
  static std::optional<SequenceGaps> For(Key T::*key, Counter T::*counter) {
    T probe{};
    probe.*key = static_cast<Key>(kProbeKey);
    probe.*counter = static_cast<Counter>(kProbeCounter);
    return FromProbe(probe, true);
  }
  // The same for a keyless topic (one instance: Markers3D, GroundTruth).
  template <typename T, typename Counter>
  static std::optional<SequenceGaps> ForKeyless(Counter T::*counter) {
    T probe{};
    probe.*counter = static_cast<Counter>(kProbeCounter);
    return FromProbe(probe, false);
  }

  // One sample as it travelled (little-endian CDR, as every writer of this project sends).
  void Observe(std::span<const std::uint8_t> cdr) {
    if (cdr.size() < *counter_offset_ + 8 || (key_offset_ && cdr.size() < *key_offset_ + 4))
      return;  // not a sample of this layout; the decoders will say what it is
    std::uint64_t counter = 0;
    std::memcpy(&counter, cdr.data() + *counter_offset_, 8);
    std::int32_t key = 0;
    if (key_offset_) std::memcpy(&key, cdr.data() + *key_offset_, 4);
    auto [it, first] = last_.try_emplace(key, counter);
    if (!first) {
      if (counter > it->second + 1) gaps_ += counter - it->second - 1;
      it->second = counter;
    }
  }
  std::uint64_t gaps() const { return gaps_; }

 private:
  static constexpr std::uint64_t kProbeCounter = 0x0123456789abcdefULL;
  static constexpr std::uint32_t kProbeKey = 0x5a3c1e7d;

  template <typename T>
  static std::optional<SequenceGaps> FromProbe(const T& probe, bool keyed) {
    std::vector<std::uint8_t> bytes;
    if (!dds::EncodeCdr(probe, bytes).ok()) return std::nullopt;
    SequenceGaps g;
    g.counter_offset_ = Find(bytes, kProbeCounter, 8);
    if (keyed) g.key_offset_ = Find(bytes, kProbeKey, 4);
    if (!g.counter_offset_ || (keyed && !g.key_offset_)) return std::nullopt;
    return g;
  }

  static std::optional<std::size_t> Find(const std::vector<std::uint8_t>& bytes,
                                         std::uint64_t value,
                                         std::size_t width) {
    std::uint8_t pattern[8];
    std::memcpy(pattern, &value, 8);  // little-endian host, as EncodeCdr writes native order
    for (std::size_t at = 4; at + width <= bytes.size(); ++at)
      if (std::memcmp(bytes.data() + at, pattern, width) == 0) return at;
    return std::nullopt;
  }

  std::optional<std::size_t> key_offset_;
  std::optional<std::size_t> counter_offset_;
  std::map<std::int32_t, std::uint64_t> last_;
  std::uint64_t gaps_ = 0;
};

}  // namespace lvt::recorder
