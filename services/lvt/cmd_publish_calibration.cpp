// `lvt publish-calibration --lab LAB --unit N --version V [--internal F] [--lvt F]`: a unit's
// calibration files as a UnitCalibration sample (durable, keyed by unit) to the running lab,
// for a unit added while the lab runs (docs/operations.md "Adding a unit") or a calibration
// redone by hand. The running tracker takes any unit whose calibration arrives; gateways and
// controllers take a newer version of their own unit. The sample lives as long as this
// command does (TRANSIENT_LOCAL keeps it for late readers only while its writer exists), so it
// waits for the services it expects and lingers; a service started later reads its unit's
// files from the lab config instead. In a secure lab it publishes as the operator identity.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "command_registry.h"
#include "config/lab_config.h"
#include "dds/entities.h"
#include "dds/topics.h"
#include "lab_participant.h"
#include "runtime/number_option.h"
#include "runtime/service.h"
#include "wire/unit_calibration.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;

struct PublishArgs {
  std::string lab;
  int unit = 0;
  std::int64_t version = 0;
  std::string internal;  // default: the lab's [[unit]] internal_calibration
  std::string lvt;       // default: the lab's [[unit]] lvt_calibration
  int readers = 1;       // wait for this many matched readers before writing
  double wait_s = 30.0;
  double linger_s = 10.0;
};

int Publish(const PublishArgs& args) {
  const config::ConfigResult loaded = config::LoadLabConfig(args.lab);
  if (!loaded.usable()) {
    std::cerr << loaded.ErrorText() << "\nlvt publish-calibration: the lab config has errors\n";
    return 2;
  }
  const config::LabConfig& lab = *loaded.config;
  std::string internal = args.internal;
  std::string lvt = args.lvt;
  if (const config::UnitConfig* unit = lab.FindUnit(args.unit)) {
    if (internal.empty()) internal = unit->internal_calibration.string();
    if (lvt.empty()) lvt = unit->lvt_calibration.string();
  }
  if (lvt.empty()) {
    std::cerr << "lvt publish-calibration: no LVT calibration for unit " << args.unit
              << ": give --lvt FILE (and --internal FILE), or add them to its [[unit]]\n";
    return 2;
  }
  wire::LoadedUnitCalibration files = wire::LoadUnitCalibrationFiles(args.unit, internal, lvt);
  if (!files.ok) {
    std::cerr << "lvt publish-calibration: " << files.error << "\n";
    return 2;
  }
  files.data.version = static_cast<std::uint32_t>(args.version);
  files.data.t_created_ns = runtime::LabClockNs();
  wire::UnitCalibrationSample sample;
  std::string error;
  if (!wire::ToSample(files.data, sample, error)) {
    std::cerr << "lvt publish-calibration: unit " << args.unit << ": " << error << "\n";
    return 2;
  }
  std::string error_text;
  const std::unique_ptr<dds::Participant> joined =
      OperatorParticipant(lab, lab.dds_domain, error_text);
  if (!joined) {
    std::cerr << "lvt publish-calibration: " << error_text << "\n";
    return 2;
  }
  const dds::Participant& participant = *joined;
  dds::Topic<lvt_UnitCalibration> topic(participant);
  dds::Writer<lvt_UnitCalibration> writer(participant, topic);
  const auto to_ns = [](double s) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
  };
  if (!writer.WaitForReaders(static_cast<std::uint32_t>(args.readers), to_ns(args.wait_s)).ok()) {
    std::cerr << "lvt publish-calibration: only " << writer.matched_readers() << " of "
              << args.readers << " UnitCalibration readers (tracker, gateway, controller) in DDS "
              << "domain " << lab.dds_domain << " after " << args.wait_s
              << " s; is the lab running? Publishing anyway\n";
  }
  if (const dds::Status written = writer.Write(sample.sample()); !written.ok()) {
    std::cerr << "lvt publish-calibration: " << written.message() << "\n";
    return 1;
  }
  std::cout << "published unit " << args.unit << " calibration version " << args.version << " ("
            << lvt << (internal.empty() ? "" : ", " + internal) << ") to DDS domain "
            << lab.dds_domain << ": " << writer.matched_readers() << " reader(s) matched; staying "
            << args.linger_s << " s for late readers (a service's log says whether it took it)"
            << std::endl;  // shown now, not when it exits (a pipe buffers)
  std::this_thread::sleep_for(to_ns(args.linger_s));
  return 0;
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(publish_calibration, [](CLI::App& app) {
  app.description("publish a unit's calibration files to the running lab (UnitCalibration)");
  auto args = std::make_shared<lvt::cli::PublishArgs>();
  app.add_option("--lab", args->lab, "lab config file (TOML)")->required();
  app.add_option("--unit", args->unit, "unit id")
      ->required()
      ->check(lvt::runtime::IntegerIn(1, 65535, "give the unit's id"));
  app.add_option("--version",
                 args->version,
                 "calibration version: above the one in use (files at a service's start are 1)")
      ->required()
      ->check(lvt::runtime::IntegerIn(1, 4294967295, "give a version above the one in use"));
  app.add_option("--internal", args->internal, "internal calibration (default: the [[unit]]'s)");
  app.add_option("--lvt", args->lvt, "LVT calibration (default: the [[unit]]'s)");
  app.add_option("--readers", args->readers, "readers to wait for before writing")
      ->check(lvt::runtime::IntegerIn(0, 1000, "give a count, e.g. the default 1 (the tracker)"));
  app.add_option("--wait", args->wait_s, "seconds to wait for them")
      ->check(lvt::runtime::NumberIn(0.0, 600.0, "give seconds, e.g. the default 30"));
  app.add_option("--linger", args->linger_s, "seconds to keep the sample for late readers")
      ->check(lvt::runtime::NumberIn(0.0, 86400.0, "give seconds, e.g. the default 10"));
  return [args] { return lvt::cli::Publish(*args); };
});
