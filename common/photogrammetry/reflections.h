// Where a marker's reflections fall in a camera, and how far they pull its image (thesis 3.2).
//
// A SELSPOT detector reports one intensity-weighted centroid of all the light of a pulse slot.
// A flat specular surface shows the camera the marker's mirror image P' (P reflected across
// the surface's plane); when P' projects into the detector's field and its light path meets
// the surface within its extent, the detector reports
//
//   x_m = (x_d + sum_k q_k x_k) / (1 + sum_k q_k)
//       = x_d + b,   b = sum_k q_k (x_k - x_d) / (1 + sum_k q_k),
//
// x_d the direct image, x_k the image of reflection k, q_k its intensity relative to the
// direct image. The bias b is what this file predicts (docs/tracker.md, "Reflections", has the
// derivation and the limits of the model).
//
// Relative intensity. Both images are the same LED seen through the same unit mirror, so the
// LED power and the unit mirror's reflectance cancel; what remains is the surface's
// reflectance rho at the angle of incidence, the inverse square of the unfolded path lengths
// and the LED's emission lobe:
//
//   q = rho (L_d / L_r)^2 cos^n(a_r) / cos^n(a_d),
//
// L_d = |P - c| and L_r = |P' - c| (c the virtual camera's centre, eq. 5.21), a_d and a_r the
// angles between the LED's axis and the two paths as they leave it, n the lobe's exponent, 0
// when the reflected path leaves behind the LED. Where the LED points is known for a marker of
// a rigid body whose model gives its axis, once the body's pose is known; otherwise the axis
// is taken along the direct path (a_d = 0: the camera does see the LED), so a_r is the angle
// beta between the two paths at the LED and the factor cos^n(beta). That guess is wrong by the
// LED's real tilt, most for a reflector far to the side (a wall seen at 70 degrees off the
// LED's axis may get light the guess denies): the spread is what makes a predicted bias
// uncertain (`ReflectionModel::relative_intensity_uncertainty`, larger without a known axis).
//
// The physics here is the tracker's own model, written from the optics (Born & Wolf 1.5.3 for
// Fresnel's equations); the virtual lab computes its reflections independently, by tracing
// light paths through each unit's mirror, so comparing the two tests this model.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "photogrammetry/camera_model.h"
#include "photogrammetry/triangulation.h"

namespace lvt::photogrammetry {

// A flat rectangle of the room: a specular reflector (floor, panel, window) or a baffle that
// hides light paths crossing it.
struct Surface {
  std::string name;
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit; a reflector reflects on this side
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();      // in-plane direction of half_height_m
  double half_width_m = 0.0;
  double half_height_m = 0.0;
  // Specular reflectance; with refractive_index > 0, the fraction of the Fresnel reflectance
  // of a smooth dielectric of that index that stays specular (a floor's gloss). 0: a baffle.
  double reflectance = 0.0;
  double refractive_index = 0.0;
};

// Unpolarised Fresnel power reflectance from air into a dielectric of index n >= 1 at the
// angle of incidence whose cosine is given (Born & Wolf 1.5.3): the mean of the s and p
// reflectances, 0.04 at normal incidence for n = 1.5, rising to 1 at grazing incidence.
double FresnelReflectance(double cos_incidence, double n);

// The specular reflectance of `surface` for light arriving at the given cosine of incidence.
double SurfaceReflectance(const Surface& surface, double cos_incidence);

struct ReflectionModel {
  std::vector<Surface> reflectors;
  std::vector<Surface> baffles;
  // The detector's field in normalised image units (|x|, |y| at most this): SELSPOT's
  // 4096 SU square at d ~ 7640 SU is +-0.268 (a 30 degree field, 1.4).
  double field_half_width_normalized = 0.268;
  // Emission lobe of the lab's LEDs, intensity ~ cos^n of the angle off their axis: n = 2 is
  // a 45 degree half-power angle, a broad-lobe infrared LED's data sheet figure.
  double led_emission_exponent = 2.0;
  // Relative standard deviation of a predicted q: the LED axis off the direct path (for paths
  // beta apart, a tilt t towards or away from the reflected path changes cos^2(beta) by about
  // 2 t tan(beta): 20 % at t = 20 deg, beta = 15 deg) and the surface's reflectance as surveyed.
  double relative_intensity_uncertainty = 0.25;
  // With the LED's axis known, what remains is the surface's reflectance and the LED's lobe.
  double relative_intensity_uncertainty_known_axis = 0.1;

  bool empty() const { return reflectors.empty(); }
};

struct PredictedReflection {
  int surface = -1;  // index into reflectors
  Eigen::Vector2d image_normalized = Eigen::Vector2d::Zero();
  double relative_intensity = 0.0;  // q_k
};

struct CentroidBias {
  // b: the predicted shift of the measured image from the direct image, normalised units.
  Eigen::Vector2d shift_normalized = Eigen::Vector2d::Zero();
  // Its standard deviation from the uncertainty of the q_k (first order, per unit of b's
  // magnitude along b): what a correction by `shift_normalized` leaves.
  double shift_std_normalized = 0.0;
  std::vector<PredictedReflection> reflections;
  bool any() const { return !reflections.empty(); }
};

// The reflections of a marker at `marker_m` that `camera` sees in its field, and the bias they
// give its centroid. Empty when the marker's direct image is not in front of the camera.
// `led_axis`: the unit direction the LED points in (global frame), when known.
CentroidBias PredictCentroidBias(const ReflectionModel& model,
                                 const CameraPose& camera,
                                 const Eigen::Vector3d& marker_m,
                                 const std::optional<Eigen::Vector3d>& led_axis = std::nullopt);

// A point triangulated from rays whose centroids reflections may have pulled.
struct ReflectionCorrectedPoint {
  TriangulatedPoint point;         // from the corrected rays (or the measured ones)
  TriangulatedPoint plain;         // from the measured rays, where the correction started
  std::vector<CentroidBias> bias;  // per input ray, at the final point
  // Per input ray: the predicted bias over the image noise of that ray (|b| / sigma_i).
  std::vector<double> bias_sigmas;
  // Per input ray: what a correction leaves (shift_std) over the image noise of the ray.
  std::vector<double> residual_bias_sigmas;
  int iterations = 0;
  bool corrected = false;  // some ray's bias was above the negligible level and removed
  // The fixed point settled within max_iterations (false: it was still moving, and the point
  // is the last iterate, not a solution).
  bool converged = true;
};

struct ReflectionCorrectionOptions {
  // Image noise of a ray of weight 1 (normalised units); a ray of weight w has sigma / sqrt(w).
  double image_sigma_normalized = 1.3e-4;
  // A predicted bias below this many sigma is left alone (it is within the noise).
  double negligible_sigmas = 1.0;
  int max_iterations = 40;
  // Iteration stops when the point moves less than this.
  double tolerance_m = 1e-7;
};

// Triangulates, predicts each ray's centroid bias at the point, removes it from the
// measurement and triangulates again, until the point settles: a fixed point of
// m_i = x_d,i(P) + b_i(P). `triangulation` is used for every solve; the result's status is
// that of the last. A corrected ray's weight falls by what the correction leaves (its image
// variance sigma^2 / w grows by shift_std^2), so the point's covariance says how well it is
// known.
ReflectionCorrectedPoint TriangulateCorrectingReflections(
    const std::vector<RayObservation>& rays,
    const ReflectionModel& model,
    const TriangulationOptions& triangulation = {},
    const ReflectionCorrectionOptions& options = {},
    const std::optional<Eigen::Vector3d>& led_axis = std::nullopt);

}  // namespace lvt::photogrammetry
