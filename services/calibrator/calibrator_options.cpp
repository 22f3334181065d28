#include "calibrator_options.h"

#include "plan.h"

namespace lvt::calibrator {
namespace {

std::filesystem::path Resolve(const config::LabConfig& lab, const std::string& path) {
  if (path.empty()) return {};
  const std::filesystem::path p(path);
  return p.is_absolute() ? p : lab.path.parent_path() / p;
}

}  // namespace

std::vector<config::ConfigError> ReadCalibratorConfig(const config::LabConfig& lab,
                                                      const std::string& service_name,
                                                      CalibratorConfig& out) {
  config::ServiceKeys keys(lab, service_name);
  const std::string plan = keys.String("plan", "");
  const std::string output = keys.String("output_dir", "");
  out.exit_when_done = keys.Bool("exit_when_done", out.exit_when_done);
  out.republish_latest = keys.Bool("republish_latest", out.republish_latest);
  keys.RejectUnknownKeys();
  if (out.plan.empty()) out.plan = Resolve(lab, plan);
  if (out.output_dir.empty()) out.output_dir = Resolve(lab, output);
  std::vector<config::ConfigError> errors = keys.errors();
  const std::string section = "services." + service_name;
  if (out.output_dir.empty())
    errors.push_back({lab.path.string(),
                      section + ".output_dir",
                      "give the folder of the versioned calibrations, e.g. "
                      "\"/var/lib/lvt/calibration\"",
                      0});
  if (!out.plan.empty()) {
    const PlanResult loaded = LoadPlan(out.plan);
    errors.insert(errors.end(), loaded.errors.begin(), loaded.errors.end());
  }
  return errors;
}

std::vector<config::ConfigError> CheckCalibratorConfig(const config::LabConfig& lab) {
  CalibratorConfig unused;
  return ReadCalibratorConfig(lab, "calibrator", unused);
}

}  // namespace lvt::calibrator
