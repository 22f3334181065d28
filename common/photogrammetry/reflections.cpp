#include "photogrammetry/reflections.h"

#include <algorithm>
#include <cmath>
#include <optional>

namespace lvt::photogrammetry {
namespace {

double SignedDistance(const Surface& s, const Eigen::Vector3d& x) {
  return s.normal.dot(x - s.centre_m);
}

// The in-plane axes of a surface: `up` made orthogonal to the normal, and the width axis.
struct PlaneAxes {
  Eigen::Vector3d width, height;
};
PlaneAxes AxesOf(const Surface& s) {
  const Eigen::Vector3d height = (s.up - s.up.dot(s.normal) * s.normal).normalized();
  return {s.normal.cross(height), height};
}

bool WithinExtent(const Surface& s, const Eigen::Vector3d& on_plane) {
  const PlaneAxes axes = AxesOf(s);
  const Eigen::Vector3d offset = on_plane - s.centre_m;
  return std::abs(offset.dot(axes.width)) <= s.half_width_m &&
         std::abs(offset.dot(axes.height)) <= s.half_height_m;
}

// Where the segment a-b crosses the surface's rectangle, if it does.
std::optional<Eigen::Vector3d> Crossing(const Surface& s,
                                        const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b) {
  const double da = SignedDistance(s, a);
  const double db = SignedDistance(s, b);
  if ((da > 0.0) == (db > 0.0) || da == db) return std::nullopt;
  const Eigen::Vector3d x = a + (da / (da - db)) * (b - a);
  if (!WithinExtent(s, x)) return std::nullopt;
  return x;
}

bool Hidden(const ReflectionModel& model, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::any_of(model.baffles.begin(), model.baffles.end(), [&](const Surface& baffle) {
    return Crossing(baffle, a, b).has_value();
  });
}

bool InField(const ReflectionModel& model, const Eigen::Vector2d& x) {
  return std::abs(x.x()) <= model.field_half_width_normalized &&
         std::abs(x.y()) <= model.field_half_width_normalized;
}

}  // namespace

double FresnelReflectance(double cos_incidence, double n) {
  // r_s = (cos t - n cos t') / (cos t + n cos t'), r_p = (n cos t - cos t') / (n cos t + cos t'),
  // sin t' = sin t / n (Snell); power reflectances are their squares.
  const double c = std::clamp(cos_incidence, 0.0, 1.0);
  const double sin_t = std::sqrt(1.0 - c * c) / n;
  const double c_t = std::sqrt(std::max(0.0, 1.0 - sin_t * sin_t));
  const double r_s = (c - n * c_t) / (c + n * c_t);
  const double r_p = (n * c - c_t) / (n * c + c_t);
  return 0.5 * (r_s * r_s + r_p * r_p);
}

double SurfaceReflectance(const Surface& surface, double cos_incidence) {
  if (surface.refractive_index <= 0.0) return surface.reflectance;
  return surface.reflectance * FresnelReflectance(cos_incidence, surface.refractive_index);
}

CentroidBias PredictCentroidBias(const ReflectionModel& model,
                                 const CameraPose& camera,
                                 const Eigen::Vector3d& marker_m,
                                 const std::optional<Eigen::Vector3d>& led_axis) {
  CentroidBias out;
  const std::optional<Eigen::Vector2d> direct = ProjectNormalizedChecked(camera, marker_m);
  if (!direct) return out;
  const Eigen::Vector3d& c = camera.x_oc;
  const double direct_length = (marker_m - c).norm();
  const Eigen::Vector3d towards_camera = (c - marker_m) / direct_length;
  // The lobe's value on the direct path: 1 when the axis is guessed along it.
  const double cos_direct = led_axis ? led_axis->dot(towards_camera) : 1.0;
  if (!(cos_direct > 0.0)) return out;  // an LED facing away is not seen at all
  double total_q = 0.0;
  Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
  for (std::size_t k = 0; k < model.reflectors.size(); ++k) {
    const Surface& s = model.reflectors[k];
    if (s.reflectance <= 0.0) continue;
    // Marker and camera on the reflecting side; the camera sees the mirror image through the
    // surface where the line to it crosses the plane.
    const double marker_side = SignedDistance(s, marker_m);
    if (marker_side <= 0.0 || SignedDistance(s, c) <= 0.0) continue;
    const Eigen::Vector3d image_m = marker_m - 2.0 * marker_side * s.normal;
    const std::optional<Eigen::Vector2d> x = ProjectNormalizedChecked(camera, image_m);
    if (!x || !InField(model, *x)) continue;
    const std::optional<Eigen::Vector3d> bounce = Crossing(s, c, image_m);
    if (!bounce || Hidden(model, marker_m, *bounce) || Hidden(model, *bounce, c)) continue;
    const Eigen::Vector3d leaving = (*bounce - marker_m).normalized();
    const double cos_reflected = led_axis ? led_axis->dot(leaving) : leaving.dot(towards_camera);
    if (cos_reflected <= 0.0) continue;  // leaves behind the LED
    const double cos_incidence = std::abs(leaving.dot(s.normal));
    const double reflected_length = (image_m - c).norm();
    const double ratio = direct_length / reflected_length;
    const double q = SurfaceReflectance(s, cos_incidence) * ratio * ratio *
                     std::pow(cos_reflected / cos_direct, model.led_emission_exponent);
    if (!(q > 0.0)) continue;
    out.reflections.push_back({static_cast<int>(k), *x, q});
    total_q += q;
    weighted += q * (*x - *direct);
  }
  if (total_q > 0.0) {
    out.shift_normalized = weighted / (1.0 + total_q);
    // b = sum q_k D_k / (1 + Q); scaling every q_k by (1 + e) moves b by e b / (1 + Q).
    const double e = led_axis ? model.relative_intensity_uncertainty_known_axis
                              : model.relative_intensity_uncertainty;
    out.shift_std_normalized = e * out.shift_normalized.norm() / (1.0 + total_q);
  }
  return out;
}

ReflectionCorrectedPoint TriangulateCorrectingReflections(
    const std::vector<RayObservation>& rays,
    const ReflectionModel& model,
    const TriangulationOptions& triangulation,
    const ReflectionCorrectionOptions& options,
    const std::optional<Eigen::Vector3d>& led_axis) {
  ReflectionCorrectedPoint out;
  out.plain = Triangulate(rays, triangulation);
  out.point = out.plain;
  out.bias.assign(rays.size(), {});
  out.bias_sigmas.assign(rays.size(), 0.0);
  out.residual_bias_sigmas.assign(rays.size(), 0.0);
  if (model.empty() || !out.point.x_o.allFinite()) return out;
  // Fixed point of P = Triangulate(m_i - b_i(P)), from the plain triangulation. For a floor
  // image it contracts by about 2q / (1 + q) per step (0.6 at q = 0.4), so it takes tens of
  // steps to a micrometre; it stays with the solution nearest the measurement, which a
  // Gauss-Newton solve of the forward model did not (tried: where a reflection enters or
  // leaves the field the model jumps, and a step landed on another solution; the static map's
  // true-calibration p95 error went from 29 to 160 mm).
  std::vector<RayObservation> corrected = rays;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    bool any = false;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      out.bias[i] = PredictCentroidBias(model, rays[i].pose, out.point.x_o, led_axis);
      const double sigma =
          options.image_sigma_normalized / std::sqrt(std::max(rays[i].weight, 1e-12));
      out.bias_sigmas[i] = out.bias[i].shift_normalized.norm() / sigma;
      out.residual_bias_sigmas[i] = out.bias[i].shift_std_normalized / sigma;
      const bool remove = out.bias_sigmas[i] > options.negligible_sigmas;
      corrected[i].normalized =
          remove ? Eigen::Vector2d(rays[i].normalized - out.bias[i].shift_normalized)
                 : rays[i].normalized;
      // What the correction leaves adds to the ray's image variance: sigma^2 / w becomes
      // sigma^2 / w + s^2, so the point's covariance carries it into the rigid-body fit.
      const double r = remove ? out.residual_bias_sigmas[i] : 0.0;
      corrected[i].weight = rays[i].weight / (1.0 + r * r);
      any = any || remove;
    }
    if (!any) return out;
    out.corrected = true;
    out.iterations = iteration + 1;
    const TriangulatedPoint next = Triangulate(corrected, triangulation);
    if (!next.x_o.allFinite()) {
      out.converged = false;
      return out;
    }
    const double moved = (next.x_o - out.point.x_o).norm();
    out.point = next;
    if (moved < options.tolerance_m) return out;
  }
  out.converged = !out.corrected;
  return out;
}

}  // namespace lvt::photogrammetry
