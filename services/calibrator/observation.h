// One calibration observation of one unit (docs/calibrator.md, "Averaging"): the frames taken
// while its mirror held still, reduced to one mean image point per marker and one encoder
// reading, as a row of the calibration-data file's [lvt] section. Pure: no DDS.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cstdint>
#include <map>
#include <vector>

namespace lvt::calibrator {

struct ImageSample {
  double u_su = 0.0;  // raw detector coordinates, SU
  double v_su = 0.0;
  double intensity = 0.0;
};

struct AveragedMarker {
  Eigen::Vector2d mean_su = Eigen::Vector2d::Zero();
  Eigen::Vector2d std_su = Eigen::Vector2d::Zero();
  double intensity = 0.0;
  int samples = 0;   // frames used
  int rejected = 0;  // frames dropped as outliers
};

// Samples farther than this many robust standard deviations (1.4826 MAD) from the median, per
// axis, are outliers: a stray pulse, a flicker at the field's edge. The floor keeps the
// detector's 1 SU quantisation from making a still LED's MAD zero.
inline constexpr double kOutlierSigmas = 5.0;
inline constexpr double kOutlierFloorSu = 2.0;

// Median/MAD rejection, then mean and sample standard deviation of what is left.
AveragedMarker AverageRobustly(const std::vector<ImageSample>& samples);

// The frames of one observation, marker by marker, and the encoder angles of its window.
class ObservationAccumulator {
 public:
  void AddMarker(int marker_id, const ImageSample& sample) {
    samples_[marker_id].push_back(sample);
  }
  void AddFrame() { ++frames_; }
  void AddEncoderAngle(double angle_rad) { encoder_rad_.push_back(angle_rad); }
  int frames() const { return frames_; }
  // Markers seen in at least `min_samples` frames (after rejection).
  std::map<int, AveragedMarker> Markers(int min_samples) const;
  // Mean encoder angle over the window and its spread (rad); NaN mean without samples.
  double MeanEncoderAngle() const;
  double EncoderSpread() const;
  void Clear();

 private:
  std::map<int, std::vector<ImageSample>> samples_;
  std::vector<double> encoder_rad_;
  int frames_ = 0;
};

// The rotation nearest (Frobenius) to the mean of `rotations`: the chordal mean, which for
// rotations a few milliradians apart is their mean to second order. Identity for none.
Eigen::Matrix3d MeanRotation(const std::vector<Eigen::Matrix3d>& rotations);

// Mean raw image position of the markers of `ids` seen in a frame, and how many.
struct Centroid {
  Eigen::Vector2d su = Eigen::Vector2d::Zero();
  int markers = 0;
};

// The mirror step that moves an image centroid `c` closest to `centre`, given how it moved per
// radian (`dc_drad`, measured by a probe step): the least-squares step along the image's
// direction of motion. A mirror turn moves and rotates the image, so this is local: it is
// repeated from each new position (docs/calibrator.md, "Aiming").
double CentringStep(const Eigen::Vector2d& c,
                    const Eigen::Vector2d& dc_drad,
                    const Eigen::Vector2d& centre);

}  // namespace lvt::calibrator
