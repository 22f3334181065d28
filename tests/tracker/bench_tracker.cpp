// TrackerCore compute time per frame set (issue 6 benchmark): 2 and 4 units x 32 markers,
// with the markers grouped into 8 rigid bodies of 4 (as the walker's segments), mirrors
// turning at 2 rad/s so every marker needs its own virtual camera. One iteration = one
// instant: every unit's frame and encoder samples added, then Poll solves it.
// allocs_per_frame_set counts the heap allocations made inside the tracker's calls (AddFrame,
// AddMirrorSamples, Poll and the Solution it returns), the harness's own excluded: issue 17's
// goal is none in the steady state.
#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

namespace {
// Counted only while `g_counting` is set, by the benchmark thread around the tracker's calls.
thread_local bool g_counting = false;
std::atomic<std::int64_t> g_allocations{0};
}  // namespace

// The replaced global allocator of this benchmark binary. GCC 12 sees free() meet a pointer
// from operator new and warns (-Wmismatched-new-delete), but both sides are ours and malloc-based.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  if (g_counting) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

#include "synthetic.h"
#include "tracker_core.h"

namespace {

using namespace lvt::tracker;
using namespace lvt::tracker::testing;

void BM_TrackerFrameSet(benchmark::State& state) {
  const int n_units = static_cast<int>(state.range(0));
  const int n_markers = static_cast<int>(state.range(1));
  const auto units = UnitsFacingAcross(n_units, 2.0);
  std::vector<int> ids;
  for (int i = 0; i < n_markers; ++i) ids.push_back(i);
  std::vector<BodyDefinition> bodies;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  for (int b = 0; b + 4 <= n_markers; b += 4) {
    BodyDefinition body;
    body.name = "body" + std::to_string(b / 4);
    for (int k = 0; k < 4; ++k) {
      body.marker_ids.push_back(b + k);
      body.markers_m.emplace_back(u(rng), u(rng), u(rng));
    }
    bodies.push_back(body);
  }
  // Markers: each body at its own place in the volume.
  std::vector<Eigen::Vector3d> points(static_cast<std::size_t>(n_markers));
  const auto centres = CloudPoints(static_cast<int>(bodies.size()), 5);
  for (std::size_t b = 0; b < bodies.size(); ++b)
    for (std::size_t k = 0; k < 4; ++k)
      points[static_cast<std::size_t>(bodies[b].marker_ids[k])] =
          centres[b] + bodies[b].markers_m[k];

  TrackerCore core({}, bodies);
  for (const SyntheticUnit& unit : units) core.SetCalibration(unit.unit_id, unit.model, 1);
  // Frames precomputed so the loop times the tracker only (the mirror turns 10 mrad per frame;
  // 20 distinct frames are replayed with advancing times by shifting the mirror motion's t0).
  std::mt19937 noise(3);
  std::int64_t t = 0;
  std::uint64_t seq = 1;
  std::int64_t solved = 0;
  std::int64_t markers = 0;
  std::int64_t from_points = 0, from_rays = 0;  // which route solved the bodies
  std::vector<std::vector<FrameInput>> frames;
  for (int k = 0; k < 20; ++k) {
    std::vector<FrameInput> set;
    for (const SyntheticUnit& unit : units)
      set.push_back(MakeFrame(unit, 0, k * kFramePeriodNs, ids, points, 1.3e-4, &noise));
    frames.push_back(set);
  }
  g_allocations = 0;
  for (auto _ : state) {
    const int k = static_cast<int>((seq - 1) % 20);
    const std::int64_t offset = t - k * kFramePeriodNs;
    for (std::size_t i = 0; i < units.size(); ++i) {
      SyntheticUnit shifted = units[i];
      shifted.mirror.t0_ns += offset;
      const auto samples = EncoderSamples(shifted, t - 4'000'000, t + 5'000'000 - 1);
      FrameInput f = frames[static_cast<std::size_t>(k)][i];
      f.frame_seq = seq;
      f.t_exposure_start_ns += offset;
      f.t_exposure_end_ns += offset;
      for (MarkerObservation& m : f.markers) m.t_sample_ns += offset;
      g_counting = true;
      core.AddMirrorSamples(units[i].unit_id, samples);
      core.AddFrame(f);
      g_counting = false;
    }
    g_counting = true;
    const std::vector<Solution> out = core.Poll(t + 4'000'000);
    g_counting = false;
    solved += static_cast<std::int64_t>(out.size());
    for (const Solution& s : out) {
      markers += static_cast<std::int64_t>(s.markers.size());
      for (const BodySolution& b : s.bodies) {
        from_points += b.valid && !b.from_rays;
        from_rays += b.valid && b.from_rays;
      }
    }
    benchmark::DoNotOptimize(out);
    t += kFramePeriodNs;
    ++seq;
  }
  state.counters["allocs_per_frame_set"] =
      static_cast<double>(g_allocations.exchange(0)) / static_cast<double>(state.iterations());
  state.counters["instants"] = static_cast<double>(solved);
  state.counters["s_per_unit_marker"] = benchmark::Counter(
      static_cast<double>(n_units * n_markers),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["bodies_from_points"] = static_cast<double>(from_points);
  state.counters["bodies_from_rays"] = static_cast<double>(from_rays);
  state.counters["markers_per_instant"] =
      solved > 0 ? static_cast<double>(markers) / static_cast<double>(solved) : 0.0;
}

// {units, markers}: the issue-6 cases (2 and 4 units x 32 markers) and issue 17's scale row
// (1, 2, 4, 8 units x 64 markers); s_per_unit_marker shows how it grows.
BENCHMARK(BM_TrackerFrameSet)
    ->Args({2, 32})
    ->Args({4, 32})
    ->Args({1, 64})
    ->Args({2, 64})
    ->Args({4, 64})
    ->Args({8, 64})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
