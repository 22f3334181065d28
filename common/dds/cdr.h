// Raw CDR for the recorder and replay: encode a typed sample to the exact bytes Cyclone puts
// on the wire (4-byte encapsulation header + XCDR body, padded to 4), and decode recorded
// bytes back into a typed sample after validating them. Together with ReaderBase::TakeRaw
// this lets a recording hold the original bytes and still be read without DDS.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <span>
#include <vector>

#include "dds/entities.h"
#include "dds/status.h"

namespace lvt::dds {

// Untyped forms; T-typed wrappers below.
// Refuses (BAD_PARAMETER) a sample that violates its type, e.g. a sequence over its bound.
Status EncodeCdr(const void* sample,
                 const dds_topic_descriptor_t& descriptor,
                 std::vector<uint8_t>& out);
// `sample` must be zero-initialised or previously decoded; sequences are allocated with
// dds_alloc (free with dds_sample_free(sample, &desc, DDS_FREE_CONTENTS)). Malformed,
// truncated or out-of-bound input is refused, never read past its end.
Status DecodeCdr(std::span<const uint8_t> cdr,
                 void* sample,
                 const dds_topic_descriptor_t& descriptor);

template <typename T>
Status EncodeCdr(const T& sample, std::vector<uint8_t>& out) {
  return EncodeCdr(&sample, *TopicTraits<T>::Descriptor(), out);
}

// A decoded sample that frees its sequences when it goes out of scope.
template <typename T>
class DecodedSample {
 public:
  DecodedSample() = default;
  DecodedSample(const DecodedSample&) = delete;
  DecodedSample& operator=(const DecodedSample&) = delete;
  ~DecodedSample() { dds_sample_free(&sample_, TopicTraits<T>::Descriptor(), DDS_FREE_CONTENTS); }
  Status Decode(std::span<const uint8_t> cdr) {
    dds_sample_free(&sample_, TopicTraits<T>::Descriptor(), DDS_FREE_CONTENTS);
    sample_ = T{};
    return DecodeCdr(cdr, &sample_, *TopicTraits<T>::Descriptor());
  }
  const T& get() const { return sample_; }

 private:
  T sample_{};
};

}  // namespace lvt::dds
