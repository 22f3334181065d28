// Mirror model (thesis 5.2, eqs 5.17-5.22) against the physical reflection of physical_lab.h.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "calibration/mirror_model.h"
#include "physical_lab.h"

namespace lvt::calibration {
namespace {

using testing::Deg;

testing::UnitLayout WideLayout() {
  // Larger misalignments than any real mount, so the model is tested beyond the nominal.
  testing::UnitLayout layout;
  layout.axis_tilt_max = Deg(10.0);
  layout.gamma_dev_max = Deg(10.0);
  layout.camera_tilt_max = Deg(10.0);
  layout.offset_max = 0.05;
  layout.encoder_offset_max = Deg(180.0);
  return layout;
}

TEST(MirrorModel, MatricesHaveTheirDefiningProperties) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> angle(-3.0, 3.0);
  for (int i = 0; i < 1000; ++i) {
    const double g = angle(rng);
    const double t1 = angle(rng);
    const double t2 = angle(rng);
    const Eigen::Matrix3d m = MirrorRotationMatrix(g, t1);
    EXPECT_NEAR(m.determinant(), 1.0, 1e-12);
    EXPECT_LT((m * m.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    // The axis is fixed by M_Theta.
    EXPECT_LT((m * MirrorAxisInMirror(g) - MirrorAxisInMirror(g)).norm(), 1e-12);
    // Rotations about one axis commute and add (the encoder-zero gauge of MIRROR-MODEL.md).
    EXPECT_LT((MirrorRotationMatrix(g, t1 + t2) - m * MirrorRotationMatrix(g, t2)).norm(), 1e-12);
  }
  EXPECT_EQ(ReflectionMatrix().determinant(), -1.0);
  EXPECT_LT((MirrorTiltMatrix(0.3) * MirrorTiltMatrix(-0.3) - Eigen::Matrix3d::Identity()).norm(),
            1e-15);
}

TEST(MirrorModel, VirtualCameraEqualsPhysicalReflection) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  int compared = 0;
  for (int trial = 0; trial < 500; ++trial) {
    testing::UnitLayout layout = WideLayout();
    layout.camera_centre = Eigen::Vector3d(sym(rng), sym(rng), sym(rng));
    const testing::PhysicalUnit phys = testing::MakeUnit(rng, layout);
    const UnitModel unit =
        UnitFromPhysical(phys.camera, phys.axis_direction, phys.mirror_origin, phys.normal_at_zero);
    const photogrammetry::CameraPose real = RealCamera(unit);
    EXPECT_LT((real.M - phys.camera.M).norm(), 1e-12);
    EXPECT_LT((real.x_oc - phys.camera.x_oc).norm(), 1e-12);
    EXPECT_LT((MirrorAxisInGlobal(unit) - phys.axis_direction).norm(), 1e-12);
    for (int k = 0; k < 10; ++k) {
      const double theta = Deg(180.0) * sym(rng);
      const photogrammetry::CameraPose virt = VirtualCameraAtAngle(unit, theta);
      EXPECT_NEAR(virt.M.determinant(), -1.0, 1e-12);
      EXPECT_LT((virt.M * virt.M.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
      // x_oc is the real centre reflected across the current physical mirror plane.
      const Eigen::Vector3d n = testing::PhysicalNormal(phys, theta);
      EXPECT_LT((MirrorNormalInGlobal(unit, theta) - n).norm(), 1e-12);
      const Eigen::Vector3d reflected_centre =
          testing::ReflectAcrossPlane(phys.camera.x_oc, phys.mirror_origin, n);
      EXPECT_LT((virt.x_oc - reflected_centre).norm(), 1e-12);
      // Images: model projection == physical reflection, for markers in front of the mirror.
      for (int j = 0; j < 10; ++j) {
        const Eigen::Vector3d view =
            (virt.M.transpose() * Eigen::Vector3d(0.3 * sym(rng), 0.3 * sym(rng), 1.0))
                .normalized();
        const Eigen::Vector3d marker = virt.x_oc + (1.0 + 4.0 * std::abs(sym(rng))) * view;
        const auto observed = testing::ObserveThroughMirror(phys, theta, marker, 10.0);
        if (!observed) continue;
        const Eigen::Vector2d predicted = photogrammetry::ProjectNormalized(virt, marker);
        EXPECT_LT((predicted - *observed).norm(), 1e-12);
        // Ray tracing: the ray of the virtual camera through the image passes the marker.
        const photogrammetry::Ray ray = photogrammetry::RayThroughNormalized(virt, *observed);
        const Eigen::Vector3d d = marker - ray.origin;
        EXPECT_LT((d - d.dot(ray.direction) * ray.direction).norm(), 1e-10);
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 10000);
}

// 6.2.1: the virtual centre sweeps a circle about the rotation axis. Exactly so only when the
// real centre is on the axis (then x_oc(theta) = p + Rot(theta) (reflected centre at 0 - p));
// the radius is the distance of the *reflected* centre from the axis (about the mirror height),
// not of the real centre (MIRROR-MODEL.md says the latter: that is wrong, see
// docs/mirror-model.md).
TEST(MirrorModel, VirtualCentreSweepsCircleWhenCameraOnAxis) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    testing::PhysicalUnit phys = testing::MakeUnit(rng, WideLayout());
    phys.camera.x_oc = phys.mirror_origin - (0.1 + 0.2 * std::abs(sym(rng))) * phys.axis_direction;
    const UnitModel unit =
        UnitFromPhysical(phys.camera, phys.axis_direction, phys.mirror_origin, phys.normal_at_zero);
    const auto dist_to_axis = [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d d = p - phys.mirror_origin;
      return (d - d.dot(phys.axis_direction) * phys.axis_direction).norm();
    };
    const auto height = [&](const Eigen::Vector3d& p) {
      return (p - phys.mirror_origin).dot(phys.axis_direction);
    };
    const Eigen::Vector3d c0 = VirtualCameraAtAngle(unit, 0.0).x_oc;
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d c = VirtualCameraAtAngle(unit, 3.0 * sym(rng)).x_oc;
      EXPECT_NEAR(dist_to_axis(c), dist_to_axis(c0), 1e-12);
      EXPECT_NEAR(height(c), height(c0), 1e-12);
    }
    EXPECT_GT(dist_to_axis(c0), 0.05);
  }
}

// 5.26-5.30: M_AB = M_A M_B^-1 is a similarity transform of M_Theta_AB by M_cm, so both have
// the same trace and M_cm maps the rotation axis of M_AB onto that of M_Theta_AB (5.31).
TEST(MirrorModel, RelativeMatricesAreSimilarityTransforms) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const testing::PhysicalUnit phys = testing::MakeUnit(rng, WideLayout());
    const UnitModel unit =
        UnitFromPhysical(phys.camera, phys.axis_direction, phys.mirror_origin, phys.normal_at_zero);
    const double ta = sym(rng);
    const double tb = sym(rng);
    const Eigen::Matrix3d ma = VirtualCameraAtAngle(unit, ta).M;
    const Eigen::Matrix3d mb = VirtualCameraAtAngle(unit, tb).M;
    const Eigen::Matrix3d m_ab = ma * mb.transpose();
    const Eigen::Matrix3d ra = MirrorRotationMatrix(unit.gamma_rad, ta);
    const Eigen::Matrix3d rb = MirrorRotationMatrix(unit.gamma_rad, tb);
    const Eigen::Matrix3d m_theta_ab = ra.transpose() * ReflectionMatrix() * ra * rb.transpose() *
                                       ReflectionMatrix() * rb;  // 5.28
    EXPECT_NEAR(m_ab.trace(), m_theta_ab.trace(), 1e-12);
    EXPECT_LT((m_ab - unit.M_cm.transpose() * m_theta_ab * unit.M_cm).norm(), 1e-12);
    if (std::abs(ta - tb) > 0.05) {
      const Eigen::AngleAxisd aab(m_ab);
      const Eigen::AngleAxisd atheta(m_theta_ab);
      EXPECT_LT((unit.M_cm * aab.axis() - atheta.axis()).norm(), 1e-8);
    }
  }
}

// The OCR'd 5.22 (x_oc = M_om^-1 M_Theta^-1 R M_Theta M_om x_om - x_om) does not give the
// virtual centre; the corrected form does (docs/mirror-model.md).
TEST(MirrorModel, PrintedEquation522IsWrongCorrectedOneIsRight) {
  std::mt19937 rng(4);
  int printed_wrong = 0;
  for (int trial = 0; trial < 100; ++trial) {
    testing::UnitLayout layout;
    layout.camera_centre = Eigen::Vector3d(1.0, 0.2, -0.5);
    const testing::PhysicalUnit phys = testing::MakeUnit(rng, layout);
    const UnitModel unit =
        UnitFromPhysical(phys.camera, phys.axis_direction, phys.mirror_origin, phys.normal_at_zero);
    const double theta = 0.2;
    const Eigen::Matrix3d mt = MirrorRotationMatrix(unit.gamma_rad, theta);
    const Eigen::Vector3d printed =
        unit.M_om.transpose() * mt.transpose() * ReflectionMatrix() * mt * unit.M_om * unit.x_om -
        unit.x_om;
    const Eigen::Vector3d truth = testing::ReflectAcrossPlane(
        phys.camera.x_oc, phys.mirror_origin, testing::PhysicalNormal(phys, theta));
    if ((printed - truth).norm() > 1e-3) ++printed_wrong;
    EXPECT_LT((VirtualCameraAtAngle(unit, theta).x_oc - truth).norm(), 1e-12);
  }
  EXPECT_EQ(printed_wrong, 100);
}

// Issue 10 item 7: an encoder's periodic error comes in two forms of opposite sign
// (docs/mirror-model.md): a reading error, reading = psi + A sin(k psi + phi) (the virtual
// lab's encoder), or an angle correction, psi = reading + A sin(k reading + phi). Each form,
// entered through its own setter, gives the mirror angle of a physical encoder of that form
// (physical_lab.h) to second order in A (the reading error's first-order inverse, at most
// k A^2 / 2) or exactly (the correction), and the virtual camera is the physical reflection.
// Entered through the other form's setter, the same table is off by up to 2 A.
TEST(MirrorModel, EncoderErrorFormsEachHaveTheirSetter) {
  const double amplitude = Deg(30.0 / 3600.0);  // +-30 arcsec, 6.1.1
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  for (const testing::EncoderErrorForm form :
       {testing::EncoderErrorForm::kReadingError, testing::EncoderErrorForm::kAngleCorrection}) {
    const bool reading_form = form == testing::EncoderErrorForm::kReadingError;
    double worst_right = 0.0;  // |model - physical| / (k A^2 / 2), or rad for the correction
    double worst_wrong = 0.0;  // rad
    double worst_centre = 0.0;
    for (int trial = 0; trial < 200; ++trial) {
      testing::PhysicalUnit phys = testing::MakeUnit(rng, testing::UnitLayout{});
      phys.harmonic_form = form;
      phys.harmonic_amplitude_rad = amplitude;
      phys.harmonic_cycles = 1 + trial % 3;
      phys.harmonic_phase_rad = 3.0 * sym(rng);
      // Reference orientation of the model: the mirror where the encoder reads zero, less the
      // periodic error (which the model carries separately).
      const UnitModel unit =
          UnitFromPhysical(phys.camera,
                           phys.axis_direction,
                           phys.mirror_origin,
                           testing::PhysicalNormal(phys, phys.encoder_offset_rad));
      UnitModel right = unit;
      UnitModel wrong = unit;
      const int k = phys.harmonic_cycles;
      const double phi = phys.harmonic_phase_rad;
      if (reading_form) {
        SetEncoderReadingError(right, amplitude, k, phi);
        SetEncoderAngleCorrection(wrong, amplitude, k, phi);
      } else {
        SetEncoderAngleCorrection(right, amplitude, k, phi);
        SetEncoderReadingError(wrong, amplitude, k, phi);
      }
      EXPECT_EQ(right.encoder_harmonic_cycles, k);
      for (int j = 0; j < 20; ++j) {
        const double reading = 3.0 * sym(rng);
        const double psi = testing::PhysicalAngle(phys, reading) - phys.encoder_offset_rad;
        const double error = std::abs(MirrorAngleFromEncoder(right, reading) - psi);
        worst_right =
            std::max(worst_right, reading_form ? error / (0.5 * k * amplitude * amplitude) : error);
        worst_wrong = std::max(worst_wrong, std::abs(MirrorAngleFromEncoder(wrong, reading) - psi));
        const Eigen::Vector3d truth = testing::ReflectAcrossPlane(
            phys.camera.x_oc,
            phys.mirror_origin,
            testing::PhysicalNormal(phys, testing::PhysicalAngle(phys, reading)));
        worst_centre = std::max(worst_centre, (VirtualCamera(right, reading).x_oc - truth).norm());
      }
    }
    std::printf(
        "%s: model against physical %.3g %s, virtual centre %.3g m; through the other "
        "form's setter %.1f arcsec (A = 30)\n",
        reading_form ? "reading error" : "angle correction",
        worst_right,
        reading_form ? "x k A^2 / 2" : "rad",
        worst_centre,
        worst_wrong * 206264.806);
    // Measured: 1.0002 (the bound is reached; the next term is k A smaller) and 5.8e-9 m;
    // the correction to rounding, 9e-16 rad and 3e-16 m.
    if (reading_form) {
      EXPECT_LT(worst_right, 1.001);
      EXPECT_LT(worst_centre, 1e-8);
    } else {
      EXPECT_LT(worst_right, 4e-15);
      EXPECT_LT(worst_centre, 2e-15);
    }
    EXPECT_GT(worst_wrong, 1.95 * amplitude);
    EXPECT_LT(worst_wrong, 2.0 * amplitude + 1e-9);
  }
}

}  // namespace
}  // namespace lvt::calibration
