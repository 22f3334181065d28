// bench_dds: costs of the DDS layer that the services pay per sample. Loopback profile
// (ChooseProfile), domain 20. Run: build/bin/bench_dds
#include <benchmark/benchmark.h>

#include <chrono>

#include "dds/cdr.h"
#include "dds/entities.h"
#include "dds/profile.h"
#include "dds/sample_util.h"
#include "dds/topics.h"
#include "fixture_samples.h"

namespace {

using namespace std::chrono_literals;

void FullFrame(std::vector<lvt_CameraMarker>& markers, lvt_CameraFrame& frame, size_t n) {
  lvt::test::MakeFrame(1, 7, markers, frame);
  markers.resize(n);
  lvt::dds::BorrowSequence(frame.markers, std::span<lvt_CameraMarker>(markers));
}

void BM_EncodeCameraFrame(benchmark::State& state) {
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  FullFrame(markers, frame, static_cast<size_t>(state.range(0)));
  std::vector<uint8_t> bytes;
  for (auto _ : state) {
    benchmark::DoNotOptimize(lvt::dds::EncodeCdr(frame, bytes));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes.size()));
}
BENCHMARK(BM_EncodeCameraFrame)->Arg(8)->Arg(128);

void BM_DecodeCameraFrame(benchmark::State& state) {
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  FullFrame(markers, frame, static_cast<size_t>(state.range(0)));
  std::vector<uint8_t> bytes;
  (void)lvt::dds::EncodeCdr(frame, bytes);
  for (auto _ : state) {
    lvt::dds::DecodedSample<lvt_CameraFrame> decoded;
    benchmark::DoNotOptimize(decoded.Decode(bytes));
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes.size()));
}
BENCHMARK(BM_DecodeCameraFrame)->Arg(8)->Arg(128);

// Write one frame and take it back through the same participant (Cyclone's local delivery:
// serialisation, reader history, loan): the wrapper's per-sample cost without the network.
void BM_WriteTakeLocal(benchmark::State& state) {
  lvt::dds::Participant participant(20, lvt::dds::ChooseProfile());
  lvt::dds::Topic<lvt_CameraFrame> topic(participant, "BenchCameraFrame");
  lvt::dds::Writer<lvt_CameraFrame> writer(participant, topic);
  lvt::dds::Reader<lvt_CameraFrame> reader(participant, topic);
  (void)writer.WaitForReaders(1, 5s);
  std::vector<lvt_CameraMarker> markers;
  lvt_CameraFrame frame{};
  FullFrame(markers, frame, static_cast<size_t>(state.range(0)));
  for (auto _ : state) {
    ++frame.frame_seq;
    (void)writer.Write(frame);
    auto samples = reader.Take(1);
    benchmark::DoNotOptimize(samples.size());
  }
}
BENCHMARK(BM_WriteTakeLocal)->Arg(8)->Arg(128);

}  // namespace

BENCHMARK_MAIN();
