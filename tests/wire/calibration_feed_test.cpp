// The calibration feed (wire/calibration_feed.h) without DDS: files of another unit, unreadable
// files, samples for a unit the lab does not have, older or equal versions and malformed
// samples are refused, counted by reason (also on the registry) and logged once; a newer
// version is taken and its change logged once; another [[unit]]'s sample is passed over.
#include "wire/calibration_feed.h"

#include <gtest/gtest.h>
#include <prometheus/registry.h>
#include <spdlog/logger.h>
#include <spdlog/sinks/ostream_sink.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>

#include "io/unit_calibration.h"

namespace lvt::wire {
namespace {

using Refusal = CalibrationRefusal;

// Counter `name` with label reason=`reason`, or -1 when absent.
double Metric(prometheus::Registry& registry, const std::string& name, const std::string& reason) {
  for (const auto& family : registry.Collect()) {
    if (family.name != name) continue;
    for (const auto& metric : family.metric)
      for (const auto& label : metric.label)
        if (label.name == "reason" && label.value == reason) return metric.counter.value;
  }
  return -1.0;
}

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

UnitCalibrationData Calibration(int unit_id, std::uint32_t version) {
  UnitCalibrationData d;
  d.unit_id = unit_id;
  d.version = version;
  d.internal.unit_id = unit_id;
  d.internal.principal_distance_su = 7600.0;
  d.lvt.unit_id = unit_id;
  d.lvt.model.x_om = {0.5 * version, 1.0, 0.9};  // tells versions apart
  return d;
}

std::filesystem::path WriteLvtFile(const std::string& name, int unit_id) {
  const char* dir = std::getenv("LVT_BINARY_DIR");
  EXPECT_NE(dir, nullptr);
  const std::filesystem::path path = std::filesystem::path(dir ? dir : ".") / "tests" / name;
  io::LvtUnitCalibrationFile f;
  f.unit_id = unit_id;
  f.verdict = "good";
  f.principal_distance_su = 7600.0;
  EXPECT_TRUE(io::WriteLvtUnitCalibration(f, path).ok);
  return path;
}

class CalibrationFeedTest : public testing::Test {
 protected:
  CalibrationFeedTest()
      : logger_("feed_test", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_)),
        feed_(
            {.units = {1}, .lab_units = {1, 2}, .metric_prefix = "lvt_test"}, logger_, registry_) {}

  // Offers `data` as a received sample.
  CalibrationOffer Offer(const UnitCalibrationData& data) {
    UnitCalibrationSample sample;
    std::string error;
    EXPECT_TRUE(ToSample(data, sample, error)) << error;
    return feed_.OfferSample(sample.sample());
  }

  double Refused(const std::string& reason) {
    return Metric(registry_, "lvt_test_calibration_refused_total", reason);
  }

  std::ostringstream log_;
  spdlog::logger logger_;
  prometheus::Registry registry_;
  CalibrationFeed feed_;
};

TEST_F(CalibrationFeedTest, EveryReasonIsExportedFromTheStart) {
  for (const char* reason :
       {"unknown_unit", "wrong_unit", "not_newer", "malformed_sample", "bad_file"})
    EXPECT_EQ(Refused(reason), 0.0) << reason;
}

TEST_F(CalibrationFeedTest, AFileOfAnotherUnitIsRefused) {
  const CalibrationOffer offer = feed_.OfferFiles(1, "", WriteLvtFile("feed-unit2-lvt.json", 2));
  ASSERT_TRUE(offer.refused());
  EXPECT_EQ(offer.reason, Refusal::kWrongUnit);
  EXPECT_NE(offer.detail.find("is for unit 2, not unit 1"), std::string::npos) << offer.detail;
  EXPECT_EQ(feed_.version(1), 0u);
  EXPECT_EQ(feed_.refused(Refusal::kWrongUnit), 1u);
  EXPECT_EQ(Refused("wrong_unit"), 1.0);
  EXPECT_NE(log_.str().find("refused (wrong_unit)"), std::string::npos) << log_.str();
}

TEST_F(CalibrationFeedTest, AnUnreadableFileIsRefused) {
  const CalibrationOffer offer = feed_.OfferFiles(1, "", "/nonexistent/unit1-lvt.json");
  ASSERT_TRUE(offer.refused());
  EXPECT_EQ(offer.reason, Refusal::kBadFile);
  EXPECT_NE(offer.detail.find("/nonexistent/unit1-lvt.json"), std::string::npos) << offer.detail;
  EXPECT_EQ(Refused("bad_file"), 1.0);
  EXPECT_EQ(feed_.version(1), 0u);
}

TEST_F(CalibrationFeedTest, TheUnitsFileIsVersionOneAndOnlyNewerSamplesFollow) {
  const std::filesystem::path file = WriteLvtFile("feed-unit1-lvt.json", 1);
  const CalibrationOffer from_file = feed_.OfferFiles(1, "", file);
  ASSERT_TRUE(from_file.taken()) << from_file.detail;
  EXPECT_EQ(from_file.data.version, 1u);
  EXPECT_EQ(from_file.data.lvt.unit_id, 1);
  EXPECT_EQ(feed_.version(1), 1u);
  EXPECT_EQ(Count(log_.str(), "unit 1: calibration version 1 from " + file.string()), 1u)
      << log_.str();

  // Equal and older versions: refused, counted, the version in use kept.
  const CalibrationOffer equal = Offer(Calibration(1, 1));
  ASSERT_TRUE(equal.refused());
  EXPECT_EQ(equal.reason, Refusal::kNotNewer);
  const CalibrationOffer newer = Offer(Calibration(1, 3));
  ASSERT_TRUE(newer.taken());
  EXPECT_EQ(newer.data.version, 3u);
  EXPECT_EQ(newer.data.lvt.model.x_om.x(), 1.5);
  const CalibrationOffer older = Offer(Calibration(1, 2));
  ASSERT_TRUE(older.refused());
  EXPECT_EQ(older.reason, Refusal::kNotNewer);
  EXPECT_EQ(feed_.version(1), 3u);
  EXPECT_EQ(feed_.refused(Refusal::kNotNewer), 2u);
  EXPECT_EQ(Refused("not_newer"), 2.0);
  EXPECT_FALSE(IsBadInput(Refusal::kNotNewer));

  // The change to version 3 is logged once, even when version 3 comes again.
  EXPECT_TRUE(Offer(Calibration(1, 3)).refused());
  EXPECT_EQ(Count(log_.str(), "calibration version 3 in use (was 1)"), 1u) << log_.str();
  EXPECT_NE(log_.str().find("version 2 refused (not_newer)"), std::string::npos) << log_.str();
}

TEST_F(CalibrationFeedTest, AMalformedSampleIsRefusedAndLoggedOnce) {
  ASSERT_TRUE(Offer(Calibration(1, 1)).taken());
  UnitCalibrationSample good;
  std::string error;
  ASSERT_TRUE(ToSample(Calibration(1, 2), good, error)) << error;
  lvt_UnitCalibration bad = good.sample();  // shares good's sequence buffers
  bad.principal_distance_su = -1.0;
  for (int k = 0; k < 3; ++k) {
    const CalibrationOffer offer = feed_.OfferSample(bad);
    ASSERT_TRUE(offer.refused());
    EXPECT_EQ(offer.reason, Refusal::kMalformedSample);
    EXPECT_NE(offer.detail.find("principal_distance_su"), std::string::npos) << offer.detail;
  }
  EXPECT_EQ(feed_.version(1), 1u);
  EXPECT_EQ(feed_.refused(Refusal::kMalformedSample), 3u);
  EXPECT_EQ(Refused("malformed_sample"), 3.0);
  EXPECT_EQ(Count(log_.str(), "refused (malformed_sample)"), 1u) << log_.str();
  EXPECT_NE(log_.str().find("keeping version 1"), std::string::npos) << log_.str();
  // The good version 2 is still taken afterwards.
  EXPECT_TRUE(feed_.OfferSample(good.sample()).taken());
}

TEST_F(CalibrationFeedTest, SamplesOfOtherUnits) {
  // Unit 2 is the lab's but not this service's: passed over, neither counted nor logged.
  const CalibrationOffer other = Offer(Calibration(2, 5));
  EXPECT_FALSE(other.taken());
  EXPECT_FALSE(other.refused());
  EXPECT_EQ(feed_.refused_total(), 0u);
  EXPECT_EQ(feed_.version(2), 0u);
  // Unit 9 is no [[unit]] of the lab: refused.
  const CalibrationOffer unknown = Offer(Calibration(9, 1));
  ASSERT_TRUE(unknown.refused());
  EXPECT_EQ(unknown.reason, Refusal::kUnknownUnit);
  EXPECT_EQ(Refused("unknown_unit"), 1.0);
  EXPECT_EQ(log_.str().find("unit 2"), std::string::npos) << log_.str();
  EXPECT_NE(log_.str().find("unit 9: calibration version 1 refused (unknown_unit)"),
            std::string::npos)
      << log_.str();
}

// The tracker's feed (take_new_units): a unit no [[unit]] names is taken by its calibration,
// up to MAX_UNITS units in all, and from then on follows the same version rules.
TEST(CalibrationFeed, TakeNewUnitsTakesAnyUnitUpToMaxUnits) {
  std::ostringstream log;
  spdlog::logger logger("feed_new", std::make_shared<spdlog::sinks::ostream_sink_mt>(log));
  prometheus::Registry registry;
  CalibrationFeed feed(
      {.units = {1, 2}, .lab_units = {1, 2}, .metric_prefix = "lvt_new", .take_new_units = true},
      logger,
      registry);
  const auto offer = [&](int unit, std::uint32_t version) {
    UnitCalibrationSample sample;
    std::string error;
    EXPECT_TRUE(ToSample(Calibration(unit, version), sample, error)) << error;
    return feed.OfferSample(sample.sample());
  };
  EXPECT_TRUE(offer(9, 1).taken());
  EXPECT_EQ(feed.version(9), 1u);
  EXPECT_NE(log.str().find("unit 9: not a [[unit]] of the lab config; taken as a new unit"),
            std::string::npos)
      << log.str();
  EXPECT_EQ(offer(9, 1).reason, Refusal::kNotNewer);
  EXPECT_TRUE(offer(9, 2).taken());
  // Units 1, 2, 9 and 10..22: 16.
  for (int unit = 10; unit <= 22; ++unit) EXPECT_TRUE(offer(unit, 1).taken()) << unit;
  const CalibrationOffer seventeenth = offer(23, 1);
  ASSERT_TRUE(seventeenth.refused());
  EXPECT_EQ(seventeenth.reason, Refusal::kUnknownUnit);
  EXPECT_EQ(feed.version(23), 0u);
}

}  // namespace
}  // namespace lvt::wire
