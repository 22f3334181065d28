// Counter-based random numbers: each draw is a pure function of (seed, stream, keys), so a
// run is byte-for-byte repeatable whatever order units, markers or threads ask in, and the
// same physical sample (one LED pulse seen by one camera) always has the same noise.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace lvt::sim {

enum class Stream : std::uint64_t {
  kCameraNoiseU = 1,
  kCameraNoiseV = 2,
  kEncoderNoise = 3,
  kEncoderLatchJitter = 20,  // frame-sync encoder read
  kStructureError = 4,
  kTableError = 21,      // rotary table angle
  kEmissionCentre = 22,  // LED in-face shift direction
  kPlotterError = 5,
  kBlindWalk = 6,
  kDistanceMeasurement = 7,
  kDetectorNonlinearity = 8,  // keyed by the camera's nonlinearity_seed, not the lab seed
};

// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
constexpr std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

constexpr std::uint64_t HashKeys(
    std::uint64_t seed, Stream stream, std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0) {
  std::uint64_t h = Mix64(seed ^ 0x5EEDULL);
  h = Mix64(h ^ static_cast<std::uint64_t>(stream));
  h = Mix64(h ^ a);
  h = Mix64(h ^ b);
  return Mix64(h ^ c);
}

// Uniform in (0, 1), never 0 (safe for log).
inline double Uniform01(std::uint64_t h) {
  return (static_cast<double>(h >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

// Standard normal by Box-Muller from two mixed words of the key.
inline double StandardNormal(std::uint64_t h) {
  const double u1 = Uniform01(Mix64(h ^ 0xA5A5A5A5A5A5A5A5ULL));
  const double u2 = Uniform01(Mix64(h ^ 0x3C3C3C3C3C3C3C3CULL));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace lvt::sim
