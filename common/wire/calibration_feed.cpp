#include "wire/calibration_feed.h"

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/registry.h>
#include <spdlog/spdlog.h>

#include <utility>

namespace lvt::wire {
namespace {

std::string Files(const std::string& internal, const std::string& lvt) {
  if (internal.empty()) return lvt;
  if (lvt.empty()) return internal;
  return internal + " and " + lvt;
}

}  // namespace

const char* ToString(CalibrationRefusal reason) {
  switch (reason) {
    case CalibrationRefusal::kUnknownUnit:
      return "unknown_unit";
    case CalibrationRefusal::kWrongUnit:
      return "wrong_unit";
    case CalibrationRefusal::kNotNewer:
      return "not_newer";
    case CalibrationRefusal::kMalformedSample:
      return "malformed_sample";
    case CalibrationRefusal::kBadFile:
      return "bad_file";
  }
  return "unknown";
}

CalibrationFeed::CalibrationFeed(CalibrationFeedSetup setup,
                                 spdlog::logger& log,
                                 prometheus::Registry& registry)
    : units_(setup.units.begin(), setup.units.end()),
      lab_units_(setup.lab_units.begin(), setup.lab_units.end()),
      take_new_units_(setup.take_new_units),
      log_(log) {
  auto& family = prometheus::BuildCounter()
                     .Name(setup.metric_prefix + "_calibration_refused_total")
                     .Help("calibration files and UnitCalibration samples refused, by reason")
                     .Register(registry);
  // Every reason from the start, so a dashboard sees 0 rather than no series.
  for (int r = 0; r < kCalibrationRefusalCount; ++r)
    refused_metric_[r] = &family.Add({{"reason", ToString(static_cast<CalibrationRefusal>(r))}});
}

std::uint32_t CalibrationFeed::version(int unit_id) const {
  const auto it = versions_.find(unit_id);
  return it == versions_.end() ? 0 : it->second;
}

std::uint64_t CalibrationFeed::refused(CalibrationRefusal reason) const {
  return refused_[static_cast<int>(reason)];
}

std::uint64_t CalibrationFeed::refused_total() const {
  std::uint64_t total = 0;
  for (std::uint64_t n : refused_) total += n;
  return total;
}

CalibrationOffer CalibrationFeed::Refuse(int unit_id,
                                         std::uint32_t version,
                                         CalibrationRefusal reason,
                                         std::string detail) {
  const int r = static_cast<int>(reason);
  ++refused_[r];
  refused_metric_[r]->Increment();
  const std::pair<CalibrationRefusal, std::uint32_t> key{reason, version};
  const auto last = last_logged_refusal_.find(unit_id);
  if (last == last_logged_refusal_.end() || last->second != key) {
    last_logged_refusal_[unit_id] = key;
    const std::uint32_t in_use = this->version(unit_id);
    // A repeat is routine (a publisher restarted, a durable sample seen again); the rest is
    // bad input.
    log_.log(IsBadInput(reason) ? spdlog::level::warn : spdlog::level::info,
             "unit {}: calibration version {} refused ({}): {}{}",
             unit_id,
             version,
             ToString(reason),
             detail,
             in_use > 0 ? "; keeping version " + std::to_string(in_use) : std::string());
  }
  CalibrationOffer offer;
  offer.result = CalibrationOffer::Result::kRefused;
  offer.reason = reason;
  offer.detail = std::move(detail);
  return offer;
}

CalibrationOffer CalibrationFeed::Take(UnitCalibrationData data, const std::string& source) {
  const std::uint32_t was = version(data.unit_id);
  versions_[data.unit_id] = data.version;
  // A later refusal of the same reason and version is news again after a change.
  last_logged_refusal_.erase(data.unit_id);
  if (was == 0) {
    log_.info("unit {}: calibration version {} from {}", data.unit_id, data.version, source);
  } else {
    log_.info("unit {}: calibration version {} in use (was {}): {}",
              data.unit_id,
              data.version,
              was,
              source);
  }
  CalibrationOffer offer;
  offer.result = CalibrationOffer::Result::kTaken;
  offer.data = std::move(data);
  return offer;
}

CalibrationOffer CalibrationFeed::OfferFiles(int unit_id,
                                             const std::filesystem::path& internal_calibration,
                                             const std::filesystem::path& lvt_calibration) {
  constexpr std::uint32_t kFileVersion = 1;  // files loaded at start count as version 1
  if (units_.count(unit_id) == 0)
    return Refuse(unit_id,
                  kFileVersion,
                  CalibrationRefusal::kUnknownUnit,
                  "unit " + std::to_string(unit_id) + " is not one this service calibrates");
  if (version(unit_id) >= kFileVersion)
    return Refuse(unit_id,
                  kFileVersion,
                  CalibrationRefusal::kNotNewer,
                  "files count as version 1, not newer than the version in use");
  LoadedUnitCalibration loaded =
      LoadUnitCalibrationFiles(unit_id, internal_calibration.string(), lvt_calibration.string());
  if (!loaded.ok)
    return Refuse(unit_id,
                  kFileVersion,
                  loaded.wrong_unit ? CalibrationRefusal::kWrongUnit : CalibrationRefusal::kBadFile,
                  loaded.error);
  return Take(std::move(loaded.data),
              Files(internal_calibration.string(), lvt_calibration.string()));
}

CalibrationOffer CalibrationFeed::OfferSample(const lvt_UnitCalibration& sample) {
  const int unit_id = sample.unit_id;
  // At most MAX_UNITS: every unit must fit Markers3D's unit lists (idl/lvt/types.idl).
  if (units_.count(unit_id) == 0 && lab_units_.count(unit_id) == 0 && take_new_units_ &&
      unit_id >= 1 && lab_units_.size() < static_cast<std::size_t>(lvt_MAX_UNITS)) {
    units_.insert(unit_id);
    lab_units_.insert(unit_id);
    log_.info("unit {}: not a [[unit]] of the lab config; taken as a new unit", unit_id);
  }
  if (units_.count(unit_id) == 0) {
    if (lab_units_.count(unit_id) > 0) return {};  // another unit's service takes it
    return Refuse(unit_id,
                  sample.version,
                  CalibrationRefusal::kUnknownUnit,
                  "unit " + std::to_string(unit_id) + " is not a [[unit]] of the lab config");
  }
  if (sample.version <= version(unit_id))
    return Refuse(unit_id,
                  sample.version,
                  CalibrationRefusal::kNotNewer,
                  "not newer than the version in use");
  UnitCalibrationData data;
  std::string error;
  if (!FromSample(sample, data, error))
    return Refuse(unit_id, sample.version, CalibrationRefusal::kMalformedSample, error);
  const std::string files = Files(data.internal_calibration_file, data.lvt_calibration_file);
  const std::string source = files.empty() ? "UnitCalibration" : "UnitCalibration (" + files + ")";
  return Take(std::move(data), source);
}

}  // namespace lvt::wire
