// The camera/mirror unit model of thesis 5.2 (eqs 5.1, 5.8-5.9, 5.17-5.22), re-derived in
// docs/mirror-model.md.
//
// Frames: global o, real camera c, mirror m at its reference orientation (mirror z = surface
// normal into real space, mirror origin on the surface where the rotation axis meets it).
//   x_m = M_cm (x_c - x_cm)   (5.8)      x_m = M_om (x_o - x_om)   (5.9)
// At mirror angle theta the mirror axes are M_Theta M_cm (resp. M_Theta M_om) with
//   M_Theta = M_gamma M_theta M_gamma^-1   (5.19)
// and the virtual camera seen through the mirror is x_c = M (x_o - x_oc) with
//   M    = M_cm^-1 M_Theta^-1 R M_Theta M_om                  (5.21)
//   x_oc = x_om - M_om^T M_Theta^T R M_Theta M_cm x_cm         (5.22, corrected: the OCR'd
//          form uses x_om where x_cm belongs and drops M_cm).
// det M = -1 always: a virtual camera is improper.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "photogrammetry/camera_model.h"

namespace lvt::calibration {

// The thesis' mirror drive: 655,360 encoder pulses per revolution (6.1.1). The default of a
// unit that does not state its own encoder.
inline constexpr std::int64_t kThesisEncoderCountsPerRev = 655360;

// Eq. 5.1: reflection in mirror coordinates.
Eigen::Matrix3d ReflectionMatrix();
// Eq. 5.17: basis rotation by gamma about x.
Eigen::Matrix3d MirrorTiltMatrix(double gamma_rad);
// Eq. 5.18: basis rotation by theta about y.
Eigen::Matrix3d MirrorTurnMatrix(double theta_rad);
// Eq. 5.19: M_Theta = M_gamma M_theta M_gamma^-1. It is the basis rotation by theta about the
// mirror rotation axis, whose direction in reference mirror coordinates is
// MirrorAxisInMirror(gamma) = (0, cos gamma, -sin gamma).
Eigen::Matrix3d MirrorRotationMatrix(double gamma_rad, double theta_rad);
Eigen::Vector3d MirrorAxisInMirror(double gamma_rad);

// The constant parameters of one camera/mirror unit (5.3): the thesis' twelve plus the tilt
// gamma of the mirror from its rotation axis (nominally pi/4) and the encoder model
//   theta = encoder - encoder_zero + c cos(k encoder) + s sin(k encoder),
// one harmonic (k cycles per revolution) of the encoder's periodic error (6.1.1), held as the
// correction added to a reading, a function of the reading. The zero is a gauge freedom
// (MIRROR-MODEL.md "gauge"): a change of it is absorbed exactly by M_cm and M_om.
struct UnitModel {
  Eigen::Matrix3d M_cm = Eigen::Matrix3d::Identity();  // mirror_from_camera rotation
  Eigen::Vector3d x_cm = Eigen::Vector3d::Zero();      // mirror origin in camera coords (m)
  Eigen::Matrix3d M_om = Eigen::Matrix3d::Identity();  // mirror_from_global rotation
  Eigen::Vector3d x_om = Eigen::Vector3d::Zero();      // mirror origin in global coords (m)
  double gamma_rad = 0.78539816339744831;
  double encoder_zero_rad = 0.0;
  int encoder_harmonic_cycles = 1;  // k
  double encoder_harmonic_cos_rad = 0.0;
  double encoder_harmonic_sin_rad = 0.0;
};

// An encoder's periodic error is stated in one of two forms of opposite sign
// (docs/mirror-model.md, "Encoder periodic error: two forms"); each has its own setter, so
// that a manufacturer's table cannot be entered with the wrong sign (which doubles the error).
//
// Reading error: what the encoder shows at the true angle, reading = theta + A sin(k theta +
// phi) (an accuracy plot of "reading minus true", the virtual lab's sim::EncoderSpec). The
// model takes its inverse to first order in A: theta = reading - A sin(k reading + phi), off by
// up to k A^2 / 2 (2e-8 rad for +-30 arcsec at k = 2).
void SetEncoderReadingError(UnitModel& unit,
                            double amplitude_rad,
                            int cycles_per_rev,
                            double phase_rad);
// Angle correction: what to add to a reading, theta = reading + A sin(k reading + phi).
// Exactly the model's form: c = A sin(phi), s = A cos(phi).
void SetEncoderAngleCorrection(UnitModel& unit,
                               double amplitude_rad,
                               int cycles_per_rev,
                               double phase_rad);

// The mirror angle theta of 5.18 for an encoder reading (the encoder model above).
double MirrorAngleFromEncoder(const UnitModel& unit, double encoder_angle_rad);

// Eqs 5.21 and 5.22 (corrected) at mirror angle theta (not the encoder angle).
photogrammetry::CameraPose VirtualCameraAtAngle(const UnitModel& unit, double theta_rad);
// The same at an encoder reading.
photogrammetry::CameraPose VirtualCamera(const UnitModel& unit, double encoder_angle_rad);

// The real camera: x_c = M_real (x_o - c) with M_real = M_cm^T M_om (from 5.8, 5.9) and
// c = x_om - M_om^T M_cm x_cm. It does not depend on the mirror angle.
photogrammetry::CameraPose RealCamera(const UnitModel& unit);

// The current mirror plane in global coordinates: it passes through x_om, with unit normal
// the third row of M_Theta M_om.
Eigen::Vector3d MirrorNormalInGlobal(const UnitModel& unit, double theta_rad);
// The rotation axis direction in global coordinates (right-hand positive).
Eigen::Vector3d MirrorAxisInGlobal(const UnitModel& unit);

// Builds M_cm, x_cm, M_om, x_om from a physical description: the real camera (pose), the
// rotation axis direction (unit, global), a point where the axis meets the mirror surface and
// the mirror normal into real space at theta = 0 (unit, global). The mirror frame follows 5.2.3:
// z = normal, x = axis x z normalised, y = z x x. gamma follows from the axis and normal:
// sin gamma = -axis . normal. Precondition: axis and normal not parallel.
UnitModel UnitFromPhysical(const photogrammetry::CameraPose& real_camera,
                           const Eigen::Vector3d& axis_direction,
                           const Eigen::Vector3d& mirror_origin_global,
                           const Eigen::Vector3d& normal_at_zero);

}  // namespace lvt::calibration
