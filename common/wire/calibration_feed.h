// The one way a calibration enters a service (the camera gateway, the tracker, the mirror
// controller): the unit's files from the lab config at start (version 1), then newer
// UnitCalibration samples at run time. The feed decides what is taken, with the same rules
// everywhere:
//   - a sample for a unit the lab config does not have is refused (unknown_unit), unless the
//     service takes new units (take_new_units: the tracker, which then solves with it); a sample
//     for another [[unit]] of the lab is not this service's and is passed over (each unit's
//     calibration travels on the one keyed topic, so every per-unit service sees them all);
//   - a file whose unit_id is not the unit it is configured for is refused (wrong_unit);
//   - only a version newer than the one in use is taken (not_newer: older or equal);
//   - a sample that does not convert (wire::FromSample) is refused (malformed_sample); a file
//     that cannot be read or parsed is refused (bad_file).
// Every refusal is counted by reason in <prefix>_calibration_refused_total{reason} on the
// service's registry and logged; a change of calibration is logged once, and so is a refusal:
// the same refusal again (same unit, reason and version, e.g. a durable sample re-delivered)
// is only counted. The feed keeps the version in use; the service applies what it is given.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "lvt/calibration.h"
#include "wire/unit_calibration.h"

namespace prometheus {
class Counter;
class Registry;
}  // namespace prometheus

namespace spdlog {
class logger;
}  // namespace spdlog

namespace lvt::wire {

enum class CalibrationRefusal : int {
  kUnknownUnit,
  kWrongUnit,
  kNotNewer,
  kMalformedSample,
  kBadFile,
};
inline constexpr int kCalibrationRefusalCount = 5;
// "unknown_unit", "wrong_unit", "not_newer", "malformed_sample", "bad_file": the metric label.
const char* ToString(CalibrationRefusal reason);
// A repeat of an older or equal version is not bad input; every other refusal is.
inline bool IsBadInput(CalibrationRefusal reason) {
  return reason != CalibrationRefusal::kNotNewer;
}

// What the feed did with one file set or sample.
struct CalibrationOffer {
  enum class Result { kTaken, kRefused, kNotThisService };
  Result result = Result::kNotThisService;
  CalibrationRefusal reason = CalibrationRefusal::kUnknownUnit;  // when kRefused
  std::string detail;                                            // when kRefused: what was wrong
  UnitCalibrationData data;                                      // when kTaken
  bool taken() const { return result == Result::kTaken; }
  bool refused() const { return result == Result::kRefused; }
};

struct CalibrationFeedSetup {
  std::vector<int> units;      // the units whose calibrations this service takes
  std::vector<int> lab_units;  // every [[unit]] id of the lab config (may repeat `units`)
  std::string metric_prefix;   // e.g. "lvt_tracker": <prefix>_calibration_refused_total
  // A sample for a unit that is no [[unit]] of the lab makes it one of `units` (adding a unit
  // to a running lab is then starting its gateway and controller and publishing its
  // calibration; docs/operations.md "Adding a unit").
  bool take_new_units = false;
};

class CalibrationFeed {
 public:
  CalibrationFeed(CalibrationFeedSetup setup, spdlog::logger& log, prometheus::Registry& registry);
  CalibrationFeed(const CalibrationFeed&) = delete;
  CalibrationFeed& operator=(const CalibrationFeed&) = delete;

  // The unit's files as version 1 (wire::LoadUnitCalibrationFiles): an empty path is a part
  // the service does not use or the lab config does not give.
  CalibrationOffer OfferFiles(int unit_id,
                              const std::filesystem::path& internal_calibration,
                              const std::filesystem::path& lvt_calibration);
  CalibrationOffer OfferSample(const lvt_UnitCalibration& sample);

  std::uint32_t version(int unit_id) const;  // 0: none yet (the gateway: uncorrected)

  // Refusals so far, by reason (also exported on the registry).
  std::uint64_t refused(CalibrationRefusal reason) const;
  std::uint64_t refused_total() const;

 private:
  CalibrationOffer Refuse(int unit_id,
                          std::uint32_t version,
                          CalibrationRefusal reason,
                          std::string detail);
  CalibrationOffer Take(UnitCalibrationData data, const std::string& source);

  std::set<int> units_;
  std::set<int> lab_units_;
  bool take_new_units_ = false;
  spdlog::logger& log_;
  std::map<int, std::uint32_t> versions_;
  std::uint64_t refused_[kCalibrationRefusalCount] = {};
  prometheus::Counter* refused_metric_[kCalibrationRefusalCount] = {};
  // Per unit, the last refusal logged (reason, version), so a repeat is not logged again.
  std::map<int, std::pair<CalibrationRefusal, std::uint32_t>> last_logged_refusal_;
};

}  // namespace lvt::wire
