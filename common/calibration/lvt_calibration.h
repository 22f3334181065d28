// LVT calibration (thesis 5.3, 6.2): the constant camera-to-mirror (M_cm, x_cm) and
// global-to-mirror (M_om, x_om) transforms of every camera/mirror unit, its mirror tilt gamma
// and (when the data span enough mirror angles) one harmonic of its encoder error, from images
// of the calibration structure (4.2.2) at several floor placements, table angles and mirror
// angles.
//
// Two stages:
//  1. Closed form (5.3.1) as the start: per unit, placement and mirror angle a 6-DOF resection
//     (improper M) in the structure's frame; relative matrices M_AB = M_A M_B^-1 =
//     M_cm^-1 M_Theta_AB M_cm (5.26-5.29), whose rotation axes M_cm maps onto those of
//     M_Theta_AB (5.31, 5.32). As 6.2.1 proposes, the nominal camera-to-mirror rotation is
//     factored out, M_cm = M_cm_nominal M_s, and M_s is solved from all pairs of all placements
//     at once by the polar-decomposition form ([50], end of 5.3.1): M_s = polar(V_Theta V^T).
//     That form has no "admissible half-ellipse" branch to fall off, which is where the thesis'
//     implementation broke near the pi rotation of M_cm_nominal. Pairs from different
//     placements view the structure from different azimuths, so their axes are far from
//     parallel (the sensitivity 6.2.1 warns of). M_om follows from 5.39, and x_cm, x_om from a
//     linear least-squares fit of the resected virtual centres to 5.22.
//  2. Joint bundle adjustment (Ceres) over every unit, mirror angle and placement, on image
//     residuals in SU, with a robust loss against reflections. The reference placement fixes
//     the global frame; the encoder zero is held at 0 (it is the same parameter as the mirror
//     azimuth at the reference, docs/mirror-model.md). By default the structure's own geometry
//     is refined from the camera data as well (4.2.2: "the structure's own geometry may be
//     refined"): the marker positions and the rotary table's axis in the structure frame.
//     The gauge of the refined geometry is held by seven inner constraints against the
//     nominal geometry (no translation, rotation or scale of the markers' best fit to the
//     nominal markers, docs/calibration.md), so the structure frame stays the frame in which
//     the nominal markers fit the real ones best, and the nominal size fixes the scale (the
//     thesis' shortened-baseline minimum, 6.2.2, cannot occur), or the exact sum of measured
//     distances does. Encoder readings with a stated error get one error unknown each.
// The result carries the covariance of every unit's parameters (image noise, encoder readings,
// measured distances), the RMS residual in SU, skew statistics and a verdict; a solution that
// did not converge, is inadmissible (camera behind its mirror, negative ranges, implausible
// tilt) or is not determined by the data (rank-deficient Jacobian, e.g. one mirror angle
// only) is rejected with the reason; one with a parameter poorly determined (its sigma above
// a stated limit) or a fit worse than the stated image noise is marginal, named.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calibration/mirror_model.h"
#include "geometry/rigid_transform.h"

namespace lvt::calibration {

// One averaged image of one structure marker by one unit.
struct LvtObservation {
  int unit = 0;                  // index into LvtProblem::units
  int placement = 0;             // 0 .. num_placements-1
  double table_angle_rad = 0.0;  // rotary table angle: marker at RotationY(angle) * marker
  double encoder_angle_rad = 0.0;
  int marker = 0;                                        // index into LvtProblem::structure_markers
  Eigen::Vector2d normalized = Eigen::Vector2d::Zero();  // u' = ubar / d, corrected
};

struct LvtUnitSetup {
  int unit_id = 0;
  // Only to express residuals in SU (u' * d).
  double principal_distance_su = 1.0;
  // Standard deviation of one recorded encoder reading about the true mirror angle, beyond
  // the periodic error the model carries (repeatability, the rounding of the count). The
  // observations of one unit at one placement, table angle and encoder reading share it.
  // 0: the readings are taken as exact.
  double encoder_sigma_rad = 0.0;
};

// The rotary table's axis in the structure frame: a marker m at table angle t is at
// point + Rot(direction, t) (m - point). Nominally the structure's y axis through its origin.
struct TableAxis {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitY();
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();
};

// A distance between two markers measured on the real structure (tape, caliper, CMM).
struct StructureDistance {
  int marker_a = 0;  // indices into LvtProblem::structure_markers
  int marker_b = 0;
  double distance_m = 0.0;
  double std_m = 0.0;  // of the measurement; 0: taken as exact
};

struct LvtProblem {
  std::vector<Eigen::Vector3d> structure_markers;  // structure frame, m (known geometry)
  // Optional: measured distances that fix the scale of the refined structure instead of the
  // nominal size (the scale is the one thing the camera data cannot give, docs/calibration.md;
  // e.g. the two circles' diameters across opposite markers). Used when the structure is
  // refined.
  std::vector<StructureDistance> structure_distances;
  std::vector<LvtUnitSetup> units;
  int num_placements = 0;
  std::vector<LvtObservation> observations;
  // The global frame is defined by one placement of the structure (the thesis used its
  // location 11, 6.2.2) whose pose is given here.
  int reference_placement = 0;
  geometry::RigidTransform global_from_reference_structure;
};

enum class HarmonicMode {
  kOff,   // held at zero
  kAuto,  // estimated when the unit's encoder angles span at least min_harmonic_span_rad
  kOn,    // estimated (the rank check still refuses it if the data cannot carry it)
};

struct LvtOptions {
  double nominal_gamma_rad = 0.78539816339744831;
  // Nominal camera-to-mirror rotation for the 6.2.1 factorisation; zero means "the thesis'
  // matrix at nominal gamma" (6.2.1: [[-1,0,0],[0,sin g,cos g],[0,cos g,-sin g]]).
  Eigen::Matrix3d nominal_M_cm = Eigen::Matrix3d::Zero();
  bool estimate_gamma = true;
  // Refine the structure's marker positions and its table axis from the camera data (4.2.2),
  // gauge fixed by the nominal geometry (header comment). Needs the markers to be seen at
  // several table angles; the rank check refuses it when the data cannot carry it.
  bool refine_structure = true;
  HarmonicMode harmonic = HarmonicMode::kAuto;
  int harmonic_cycles_per_rev = 1;
  double min_harmonic_span_rad = 3.14159265358979323846;
  // Cauchy loss scale in SU (reflections are gross outliers: 5.2, 6.2.1).
  double robust_scale_su = 2.0;
  // A residual above outlier_scales x robust_scale_su is an outlier: counted in the report,
  // and left out of the closed-form start's resections.
  double outlier_scales = 5.0;
  // Image noise for the covariance; <= 0 estimates it from the residuals. Given, it also
  // judges the fit (max_rms_over_image_sigma).
  double image_sigma_su = 0.0;
  double max_rms_su = 3.0;             // above: rejected
  double marginal_rms_su = 1.5;        // above: marginal
  double max_outlier_fraction = 0.05;  // above: marginal
  double gamma_tolerance_rad = 0.26;   // |gamma - nominal| above: inadmissible (15 deg)
  // Smallest eigenvalue ratio of the column-scaled normal matrix accepted as full rank: it
  // finds parameters the data do not determine at all (condition number above ~1e6).
  double rank_tolerance = 1e-12;
  // How well the data must determine each unit parameter (one standard deviation, from the
  // covariance); a parameter above its limit makes the calibration marginal, named. The
  // thesis aimed at ~10 mm static accuracy over a 7.3 m area: 1 mrad of M_cm or M_om turns a
  // ray by 7 mm at 7 m, gamma counts twice (the reflection doubles a tilt), x_cm and x_om
  // move it by as much. A harmonic known no better than a third of the encoder's +-30 arcsec
  // accuracy (6.1.1) adds about as much error as it removes.
  double max_rotation_sigma_rad = 1e-3;
  double max_position_sigma_m = 5e-3;
  double max_gamma_sigma_rad = 5e-4;
  double max_harmonic_sigma_rad = 10.0 / 206264.806;
  // With image_sigma_su given: an RMS residual above this multiple of it means the images
  // carry an error the model does not (centroid bias 3.3.1, distortion, the structure), which
  // the covariance cannot show: marginal. (The virtual lab with its centroid bias: 1.77.)
  double max_rms_over_image_sigma = 1.5;
  int max_iterations = 200;
  int num_threads = 1;
};

enum class LvtVerdict { kGood, kMarginal, kRejected };
const char* ToString(LvtVerdict verdict);

// Names of the unit parameters, in the order of LvtUnitResult::covariance:
//   w_cm (3): M_cm = Rot(w_cm) M_cm_est      x_cm (3)
//   w_om (3): M_om = Rot(w_om) M_om_est      x_om (3)
//   gamma (1), encoder harmonic cos, sin (2)
// The rotations are left perturbations of the estimate (errors: w = log(M_true M_est^T)).
inline constexpr int kUnitParameterCount = 15;
const char* UnitParameterName(int index);

struct LvtUnitResult {
  int unit_id = 0;
  UnitModel model;
  Eigen::Matrix<double, kUnitParameterCount, kUnitParameterCount> covariance =
      Eigen::Matrix<double, kUnitParameterCount, kUnitParameterCount>::Zero();
  bool gamma_estimated = false;
  bool harmonic_estimated = false;
  double encoder_span_rad = 0.0;  // shortest arc of the circle holding every reading
  double rms_su = 0.0;
  int num_observations = 0;
  int num_outliers = 0;
  int num_mirror_angles = 0;
  // Closed-form diagnostics: rotation of M_s (angle from the nominal M_cm, rad) and the
  // smallest / largest singular value of the axis cross-covariance (near 0: axes parallel).
  double closed_form_ms_angle_rad = 0.0;
  double closed_form_axis_conditioning = 0.0;
};

struct SkewStatistics {
  int pairs = 0;  // ray pairs of the same marker instant seen by two different units
  double mean_m = 0.0;
  double rms_m = 0.0;
  double max_m = 0.0;
};

struct StructureRefinement {
  bool refined = false;
  bool scale_from_distances = false;  // scale from LvtProblem::structure_distances
  // Marker positions in the structure frame (refined, or the given ones), m, and the
  // standard deviation of each (sqrt of the trace of its 3 x 3 covariance).
  std::vector<Eigen::Vector3d> markers_m;
  std::vector<double> marker_sigma_m;
  TableAxis table_axis;
  double max_change_m = 0.0;  // largest |refined - given| over the markers
  double rms_change_m = 0.0;
};

struct LvtCalibrationResult {
  std::vector<LvtUnitResult> units;
  std::vector<geometry::RigidTransform> global_from_placement;  // per placement
  // Per placement: whether it has observations. Placement ids need not be contiguous: one
  // without observations (a gap in the numbering, or all its rows refused) is left out of the
  // solve with a warning, and its pose above is the identity, not an estimate.
  std::vector<bool> placement_observed;
  StructureRefinement structure;
  double closed_form_rms_su = 0.0;
  double rms_su = 0.0;
  int num_observations = 0;
  int num_outliers = 0;
  int iterations = 0;
  double sigma_su = 0.0;  // image noise used for the covariance
  SkewStatistics skew;
  bool closed_form_ok = false;
  std::string closed_form_reason;
  LvtVerdict verdict = LvtVerdict::kRejected;
  // Why rejected or marginal, empty when good; a poorly determined parameter is named with its
  // sigma and limit ("unit 1 encoder_harmonic_cos: sigma 29.4 arcsec above 10 arcsec ...").
  std::string reason;
  std::vector<std::string> warnings;  // e.g. harmonic not estimated and why
  bool usable() const { return verdict != LvtVerdict::kRejected; }
};

// Checks the problem's indices and values; empty when valid, else the first problem.
std::string ValidateLvtProblem(const LvtProblem& problem);

// Stage 1 alone (exposed for tests and diagnostics).
struct LvtClosedFormResult {
  std::vector<UnitModel> units;
  std::vector<geometry::RigidTransform> global_from_placement;  // identity where not observed
  std::vector<double> ms_angle_rad;
  std::vector<double> axis_conditioning;
  bool ok = false;
  std::string reason;
  bool usable() const { return ok; }
};
LvtClosedFormResult LvtClosedForm(const LvtProblem& problem, const LvtOptions& options = {});

// Both stages, checks and verdict.
LvtCalibrationResult CalibrateLvt(const LvtProblem& problem, const LvtOptions& options = {});

// Structure marker in the structure frame at a table angle (rotation about the table axis,
// structure y, right-handed).
Eigen::Vector3d StructurePointAtTableAngle(const Eigen::Vector3d& marker, double table_angle_rad);
// The same about a general table axis.
Eigen::Vector3d StructurePointAtTableAngle(const Eigen::Vector3d& marker,
                                           double table_angle_rad,
                                           const TableAxis& axis);

namespace internal {
// Stage 2 (lvt_bundle.cpp, the Ceres translation unit). Fills the models, placements,
// residual statistics, covariance and rank diagnosis of `result` from the start.
struct BundleOutcome {
  bool solved = false;        // Ceres reported CONVERGENCE
  std::string solver_report;  // why not, when not
  bool full_rank = true;
  std::string rank_report;  // which parameters span the null space, when not full rank
  int iterations = 0;
};
BundleOutcome RunLvtBundle(const LvtProblem& problem,
                           const LvtOptions& options,
                           const LvtClosedFormResult& start,
                           LvtCalibrationResult* result);
}  // namespace internal

}  // namespace lvt::calibration
