// `lvt install`: puts what this build made where systemd runs it (docs/operations.md,
// "systemd"): the service binaries, the unit files of deploy/systemd with their paths filled
// in, the sysusers entry of the `lvt` user, the DDS profiles, the docs and an example lab
// config. `--root DIR` installs into a folder instead of `/` (packaging, tests).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "command_registry.h"
#include "io/text_fields.h"
#include "runtime/subprocess.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kBinaries = {"lvt",
                                            "lvt-labsim",
                                            "lvt-camera-gateway",
                                            "lvt-mirror-controller",
                                            "lvt-tracker",
                                            "lvt-recorder"};

struct InstallArgs {
  std::string root = "/";
  std::string prefix = "/usr/local";
  std::string confdir = "/etc/lvt";
  std::string source = LVT_SOURCE_TREE;  // the tree this build was configured from
  std::string example_lab = "deploy/labs/virtual-lab-2.toml";
  bool force = false;
};

// `path` (absolute, as on the target) under the install root.
fs::path Under(const InstallArgs& a, const fs::path& path) {
  return fs::path(a.root) / path.relative_path();
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

// The example lab config as installed: its DDS profile beside it, recordings and calibration
// files in the state directory (ProtectSystem=strict leaves nothing else writable, and the
// calibrator writes its results there).
std::string InstalledLab(const std::string& text) {
  std::istringstream in(text);
  std::string out, line;
  bool in_recorder = false;
  while (std::getline(in, line)) {
    const std::string_view trimmed = io::Trim(line);
    if (!trimmed.empty() && trimmed.front() == '[') in_recorder = trimmed == "[services.recorder]";
    if (trimmed.rfind("cyclonedds_profile", 0) == 0) {
      line =
          "cyclonedds_profile = \"cyclonedds/loopback.xml\"  # cyclonedds/lan.xml for several "
          "hosts";
    } else if (in_recorder && trimmed.rfind("folder", 0) == 0) {
      line = "folder = \"/var/lib/lvt/recordings\"";
    } else if (trimmed.rfind("internal_calibration", 0) == 0 ||
               trimmed.rfind("lvt_calibration", 0) == 0) {
      line = Replace(line, "\"calib/", "\"/var/lib/lvt/calib/");
    }
    out += line + "\n";
  }
  return out;
}

bool Write(const fs::path& path, const std::string& text, fs::perms perms, std::string& error) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  const io::IoStatus written = io::WriteWholeFile(path, text);
  if (!written.ok) {
    error = written.ToString();
    return false;
  }
  fs::permissions(path, perms, ec);
  if (ec) error = path.string() + ": " + ec.message();
  return !ec;
}

bool Copy(const fs::path& from, const fs::path& to, fs::perms perms, std::string& error) {
  std::string text;
  if (const io::IoStatus read = io::ReadWholeFile(from, text); !read.ok) {
    error = read.ToString();
    return false;
  }
  return Write(to, text, perms, error);
}

int Run(const InstallArgs& a) {
  for (const auto& [name, value] : {std::pair{"--prefix", a.prefix}, {"--confdir", a.confdir}}) {
    const fs::path path(value);
    bool climbs = false;
    for (const fs::path& part : path) climbs = climbs || part == "..";
    if (!path.is_absolute() || climbs) {
      std::cerr << "lvt install: " << name << " '" << value
                << "' must be an absolute path on the target system without '..' (e.g. "
                   "/usr/local, /etc/lvt); give --root DIR to install into a folder\n";
      return 2;
    }
  }
  const fs::path source(a.source);
  // Everything that will be read, before anything is written: a half install is worse than
  // none.
  for (const fs::path& needed : {source / "deploy" / "systemd",
                                 source / "deploy" / "cyclonedds" / "loopback.xml",
                                 source / "deploy" / "cyclonedds" / "lan.xml",
                                 source / "docs",
                                 source / a.example_lab}) {
    if (!fs::exists(needed)) {
      std::cerr << "lvt install: " << needed.string()
                << " not found: give the source tree with --source DIR\n";
      return 2;
    }
  }
  const fs::path bin_from = runtime::SelfExecutable().parent_path();
  for (const std::string& b : kBinaries) {
    if (!fs::exists(bin_from / b)) {
      std::cerr << "lvt install: " << (bin_from / b).string()
                << " not found: build everything first (./lvt build)\n";
      return 2;
    }
  }
  const fs::path bindir = fs::path(a.prefix) / "bin";
  const fs::path docdir = fs::path(a.prefix) / "share" / "doc" / "lvt";
  const fs::perms exec = fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                         fs::perms::others_read | fs::perms::others_exec;
  const fs::perms data = fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                         fs::perms::others_read;
  std::string error;
  std::vector<std::string> installed;
  for (const std::string& b : kBinaries) {
    if (!Copy(bin_from / b, Under(a, bindir / b), exec, error)) break;
    installed.push_back((bindir / b).string());
  }
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(source / "deploy" / "systemd", ec)) {
    if (!error.empty()) break;
    const std::string name = entry.path().filename().string();
    std::string text;
    if (const io::IoStatus read = io::ReadWholeFile(entry.path(), text); !read.ok) {
      error = read.ToString();
      break;
    }
    text = Replace(Replace(Replace(text, "@BINDIR@", bindir.string()), "@CONFDIR@", a.confdir),
                   "@DOCDIR@",
                   docdir.string());
    const fs::path to = name == "lvt.sysusers.conf" ? fs::path("/etc/sysusers.d/lvt.conf")
                                                    : fs::path("/etc/systemd/system") / name;
    if (Write(Under(a, to), text, data, error)) installed.push_back(to.string());
  }
  for (const char* profile : {"loopback.xml", "lan.xml"}) {
    if (!error.empty()) break;
    const fs::path to = fs::path(a.confdir) / "cyclonedds" / profile;
    if (Copy(source / "deploy" / "cyclonedds" / profile, Under(a, to), data, error))
      installed.push_back(to.string());
  }
  for (const auto& entry : fs::directory_iterator(source / "docs", ec)) {
    if (!error.empty()) break;
    if (entry.path().extension() != ".md") continue;
    Copy(entry.path(), Under(a, docdir / entry.path().filename()), data, error);
  }
  const fs::path lab = fs::path(a.confdir) / "lab.toml";
  if (error.empty()) {
    if (fs::exists(Under(a, lab)) && !a.force) {
      std::cout << "kept " << lab.string() << " (a lab's own config; --force replaces it)\n";
    } else {
      std::string text;
      const io::IoStatus read = io::ReadWholeFile(source / a.example_lab, text);
      if (!read.ok) {
        error = read.ToString();
      } else if (Write(Under(a, lab), InstalledLab(text), data, error)) {
        installed.push_back(lab.string() + " (example: " + a.example_lab + ")");
      }
    }
  }
  if (error.empty() && ec) error = "reading " + source.string() + ": " + ec.message();
  if (!error.empty()) {
    std::cerr << "lvt install: " << error << "\n";
    return 2;
  }
  for (const std::string& path : installed) std::cout << "installed " << path << "\n";
  std::cout << "\nnext (as root" << (a.root == "/" ? "" : ", on the target system") << "):\n"
            << "  systemd-sysusers && systemctl daemon-reload\n"
            << "  lvt check-config " << lab.string() << "\n"
            << "  systemctl enable --now lvt.target lvt-camera-gateway@1 lvt-mirror-controller@1"
               " (one pair per [[unit]])\n";
  return 0;
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(install, [](CLI::App& app) {
  app.description("install the services, systemd units, DDS profiles and an example config");
  auto args = std::make_shared<lvt::cli::InstallArgs>();
  app.add_option("--root", args->root, "install into this folder instead of / (packaging, tests)")
      ->capture_default_str();
  app.add_option("--prefix", args->prefix, "binaries in PREFIX/bin, docs in PREFIX/share/doc/lvt")
      ->capture_default_str();
  app.add_option("--confdir", args->confdir, "the lab config and DDS profiles")
      ->capture_default_str();
  app.add_option("--source", args->source, "the source tree (deploy/, docs/)")
      ->capture_default_str();
  app.add_option("--example-lab", args->example_lab, "lab config installed as CONFDIR/lab.toml")
      ->capture_default_str();
  app.add_flag("--force", args->force, "replace an existing CONFDIR/lab.toml");
  return [args] { return lvt::cli::Run(*args); };
});
