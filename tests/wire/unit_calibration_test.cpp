// UnitCalibration sample <-> unit calibration files: a calibration survives the wire (through
// the CDR codec Cyclone uses) unchanged, invalid table nodes stay invalid, and a bad sample is
// refused with the field named.
#include "wire/unit_calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "dds/cdr.h"
#include "dds/sample_util.h"
#include "dds/topics.h"

namespace lvt::wire {

using dds::BorrowSequence;
using dds::DecodedSample;
using dds::EncodeCdr;
using dds::SetString;
namespace {

UnitCalibrationData MakeCalibration() {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 3.0);
  UnitCalibrationData d;
  d.unit_id = 3;
  d.version = 4;
  d.t_created_ns = 1'700'000'000'000'000'000;
  d.internal_calibration_file = "/var/lib/lvt/unit3-internal.json";
  d.lvt_calibration_file = "/var/lib/lvt/unit3-lvt.json";
  d.source_digest = "0123456789abcdef";
  d.internal.unit_id = 3;
  d.internal.principal_distance_su = 7651.25;
  d.internal.principal_point_su = {2052.4, 2043.1};
  for (int iv = 2; iv < 49; ++iv)
    for (int iu = 2; iu < 49; ++iu) d.internal.table.SetNode(iu, iv, {n(rng), n(rng)}, true);
  d.internal.table.SetNode(10, 20, {0.0, 0.0}, false);  // an interior hole stays a hole
  d.internal.fit.rms_su = 0.41;
  d.lvt.unit_id = 3;
  calibration::UnitModel& m = d.lvt.model;
  m.M_cm = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  m.x_cm = {0.001, -0.002, 0.085};
  m.M_om = Eigen::AngleAxisd(-1.2, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  m.x_om = {1.5, -3.0, 0.885};
  m.gamma_rad = 0.7885;
  m.encoder_zero_rad = 0.0123;
  m.encoder_harmonic_cycles = 2;
  m.encoder_harmonic_cos_rad = 1.1e-4;
  m.encoder_harmonic_sin_rad = -0.7e-4;
  d.lvt.rms_su = 1.02;
  d.lvt.num_observations = 1440;
  return d;
}

TEST(UnitCalibrationSample, SurvivesTheWire) {
  const UnitCalibrationData in = MakeCalibration();
  UnitCalibrationSample sample;
  std::string error;
  ASSERT_TRUE(ToSample(in, sample, error)) << error;
  std::vector<uint8_t> cdr;
  ASSERT_TRUE(EncodeCdr(sample.sample(), cdr).ok());
  DecodedSample<lvt_UnitCalibration> decoded;
  ASSERT_TRUE(decoded.Decode(cdr).ok());

  UnitCalibrationData out;
  ASSERT_TRUE(FromSample(decoded.get(), out, error)) << error;
  EXPECT_EQ(out.unit_id, 3);
  EXPECT_EQ(out.version, 4u);
  EXPECT_EQ(out.t_created_ns, in.t_created_ns);
  EXPECT_EQ(out.lvt_calibration_file, in.lvt_calibration_file);
  EXPECT_EQ(out.source_digest, in.source_digest);
  EXPECT_EQ(out.internal.principal_distance_su, 7651.25);
  EXPECT_EQ(out.internal.principal_point_su, in.internal.principal_point_su);
  for (int iv = 0; iv < 51; ++iv) {
    for (int iu = 0; iu < 51; ++iu) {
      ASSERT_EQ(out.internal.table.NodeValid(iu, iv), in.internal.table.NodeValid(iu, iv))
          << iu << "," << iv;
      if (in.internal.table.NodeValid(iu, iv)) {
        EXPECT_EQ(out.internal.table.NodeCorrection(iu, iv),
                  in.internal.table.NodeCorrection(iu, iv));
      }
    }
  }
  EXPECT_FALSE(out.internal.table.NodeValid(10, 20));
  EXPECT_FALSE(out.internal.table.NodeValid(0, 30));  // outer ring (4.2.1)
  const calibration::UnitModel& a = in.lvt.model;
  const calibration::UnitModel& b = out.lvt.model;
  EXPECT_EQ(b.M_cm, a.M_cm);
  EXPECT_EQ(b.x_cm, a.x_cm);
  EXPECT_EQ(b.M_om, a.M_om);
  EXPECT_EQ(b.x_om, a.x_om);
  EXPECT_EQ(b.gamma_rad, a.gamma_rad);
  EXPECT_EQ(b.encoder_zero_rad, a.encoder_zero_rad);
  EXPECT_EQ(b.encoder_harmonic_cycles, 2);
  EXPECT_EQ(b.encoder_harmonic_cos_rad, a.encoder_harmonic_cos_rad);
  EXPECT_EQ(b.encoder_harmonic_sin_rad, a.encoder_harmonic_sin_rad);
  EXPECT_EQ(out.lvt.num_observations, 1440);

  // The mirror model on either side is the same virtual camera.
  const auto pa = calibration::VirtualCamera(a, 0.4);
  const auto pb = calibration::VirtualCamera(b, 0.4);
  EXPECT_LT((pa.M - pb.M).norm(), 1e-15);
  EXPECT_LT((pa.x_oc - pb.x_oc).norm(), 1e-15);
}

TEST(UnitCalibrationSample, BadSamplesNameTheField) {
  const UnitCalibrationData in = MakeCalibration();
  const auto refuse = [&](auto&& spoil, const std::string& expected) {
    UnitCalibrationSample sample;
    std::string error;
    ASSERT_TRUE(ToSample(in, sample, error)) << error;
    lvt_UnitCalibration s = sample.sample();  // shallow copy; sequences still borrowed
    std::vector<double> spare(s.correction_u_su._buffer,
                              s.correction_u_su._buffer + s.correction_u_su._length);
    spoil(s, spare);
    UnitCalibrationData out;
    out.unit_id = 99;
    EXPECT_FALSE(FromSample(s, out, error));
    EXPECT_NE(error.find(expected), std::string::npos) << error;
    EXPECT_EQ(out.unit_id, 99) << "a refused sample leaves the output untouched";
  };
  refuse([](lvt_UnitCalibration& s, auto&) { s.version = 0; }, "version 0");
  refuse([](lvt_UnitCalibration& s, auto&) { s.grid_rows = 50; }, "51 x 51");
  refuse(
      [](lvt_UnitCalibration& s, auto& spare) {
        spare.pop_back();
        BorrowSequence(s.correction_u_su, std::span<const double>(spare));
      },
      "correction_u_su");
  refuse([](lvt_UnitCalibration& s, auto&) { s.mirror_from_global_rotation[4] = 2.0; },
         "mirror_from_global_rotation");
  refuse([](lvt_UnitCalibration& s, auto&) { s.x_cm_m[1] = std::nan(""); }, "x_cm_m");
  refuse([](lvt_UnitCalibration& s, auto&) { s.principal_distance_su = -1.0; },
         "principal_distance_su");
}

TEST(UnitCalibrationSample, TooLongPathIsRefusedNotTruncated) {
  UnitCalibrationData in = MakeCalibration();
  in.lvt_calibration_file = std::string(300, 'x');
  UnitCalibrationSample sample;
  std::string error;
  EXPECT_FALSE(ToSample(in, sample, error));
  EXPECT_NE(error.find("lvt_calibration_file"), std::string::npos) << error;
}

TEST(UnitCalibrationSample, MissingFileIsNamed) {
  const LoadedUnitCalibration loaded =
      LoadUnitCalibrationFiles(2, "", "/nonexistent/unit2-lvt.json");
  EXPECT_FALSE(loaded.ok);
  EXPECT_NE(loaded.error.find("unit2-lvt.json"), std::string::npos) << loaded.error;
  const LoadedUnitCalibration none = LoadUnitCalibrationFiles(2, "", "");
  EXPECT_TRUE(none.ok);
  EXPECT_FALSE(none.has_internal);
  EXPECT_FALSE(none.has_lvt);
  EXPECT_EQ(none.data.version, 1u);
}

}  // namespace
}  // namespace lvt::wire
