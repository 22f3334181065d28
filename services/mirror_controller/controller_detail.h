// Constants and small helpers shared by the mirror controller's translation units
// (controller.cpp: modes and the control step; controller_pointing.cpp: where to point).
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace lvt::mirror_controller::detail {

inline constexpr double kPi = std::numbers::pi;
inline constexpr int kMaxMarkerId = 127;                    // IDL MAX_MARKERS - 1
inline constexpr std::int64_t kAngleHistoryNs = 200000000;  // covers any frame's latency
// Normalised image coordinates beyond tan(45 deg) cannot come from a 30 deg camera: garbage.
inline constexpr double kMaxNormalized = 1.0;
// Encoder velocity estimate: first-order filter of the sample differences. 5 ms keeps the
// quantisation (2 pi / 655360 per ms = 0.0096 rad/s) out of in_position without lagging
// the 25 rad/s^2 motions much.
inline constexpr double kVelocityFilterS = 0.005;
// Faster than any subject turns about a unit (a sprinter at 10 m/s and 1 m: 10 rad/s).
inline constexpr double kMaxSubjectRateRadS = 15.0;

inline double Seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }
inline bool Finite(double v) { return std::isfinite(v); }

}  // namespace lvt::mirror_controller::detail
