// Test input for the replay driver: a recording (docs/recording.md) whose CameraRaw channel
// holds the given messages in order: encoded frames (EncodeCameraRaw), or bytes that are not
// a CameraRaw sample (UndecodableCameraRaw).
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "dds/cdr.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "raw_frame.h"
#include "recording/recording_writer.h"

namespace lvt::camera_gateway::testing_support {

// A message that does not decode: a CDR header, then too short a body.
inline std::vector<std::uint8_t> UndecodableCameraRaw() { return {0, 1, 0, 0, 7}; }

inline std::vector<std::uint8_t> EncodeCameraRaw(const RawFrame& f) {
  std::vector<lvt_RawMarker> markers;
  for (const RawMarkerSample& m : f.markers)
    markers.push_back({m.marker_id, m.u_su, m.v_su, m.intensity, m.detected, m.t_sample_ns});
  lvt_CameraRaw raw{};
  raw.unit_id = f.unit_id;
  raw.frame_seq = f.frame_seq;
  raw.t_exposure_start_ns = f.t_exposure_start_ns;
  raw.t_exposure_end_ns = f.t_exposure_end_ns;
  dds::BorrowSequence(raw.markers, std::span<lvt_RawMarker>(markers));
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(dds::EncodeCdr(raw, bytes).ok());
  return bytes;
}

// Writes `messages` (CDR bytes) as the CameraRaw channel of a new recording at `path`; a test
// failure (not an exception) if the file cannot be written.
inline void WriteFrameRecording(const std::filesystem::path& path,
                                const std::vector<std::vector<std::uint8_t>>& messages) {
  mcap::Status status;
  auto writer = recording::RecordingWriter::Open(
      path, {}, {*recording::ChannelForTopic("CameraRaw")}, {}, "", &status);
  ASSERT_NE(writer, nullptr) << status.message;
  std::uint32_t seq = 0;
  for (const std::vector<std::uint8_t>& bytes : messages) {
    const std::uint64_t t_ns = 1000 + seq;
    ASSERT_TRUE(writer->Write(0, seq++, t_ns, t_ns, bytes).ok);
  }
  ASSERT_TRUE(writer->Close({}).ok);
}

}  // namespace lvt::camera_gateway::testing_support
