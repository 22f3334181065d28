// `lvt pki init|issue|check --lab LAB`: the public-key infrastructure of a secure lab
// (docs/operations.md, "Securing a lab"), made with the openssl command: a lab CA (EC
// prime256v1), the signed governance document, and per identity a key, a certificate and
// a signed permissions document whose grants come from common/dds/security.h. The folder
// layout is the one services read (dds::IdentityFiles).
#include <grp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command_registry.h"
#include "config/lab_config.h"
#include "dds/security.h"
#include "io/text_fields.h"
#include "runtime/number_option.h"
#include "runtime/subprocess.h"

namespace lvt::cli {
namespace {

namespace fs = std::filesystem;

struct PkiArgs {
  std::string lab;
  std::string dir;  // empty: the lab's [lab.security] pki_dir
  int days = 3650;
  bool force = false;
  std::vector<std::string> identities;  // issue
};

struct Pki {
  fs::path dir;
  int dds_domain = 0;
  int days = 3650;
};

// Runs openssl; on failure prints its output under a line saying what was being made.
bool Openssl(const std::vector<std::string>& args, const std::string& making) {
  std::vector<std::string> argv = {"/usr/bin/openssl"};
  argv.insert(argv.end(), args.begin(), args.end());
  runtime::Subprocess child(argv);
  if (!child.started()) {
    std::cerr << "lvt pki: cannot run openssl (" << child.error()
              << "); install Debian's openssl package\n";
    return false;
  }
  const std::optional<int> code = child.Wait(std::chrono::seconds(60));
  if (code == 0) return true;
  std::cerr << "lvt pki: openssl failed making " << making << ":\n" << child.output() << "\n";
  return false;
}

std::string UtcTime(std::chrono::system_clock::time_point t) {
  const std::time_t seconds = std::chrono::system_clock::to_time_t(t);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &utc);
  return text;
}

bool WriteText(const fs::path& path, const std::string& text) {
  if (const io::IoStatus written = io::WriteWholeFile(path, text); !written.ok) {
    std::cerr << "lvt pki: " << written.ToString() << "\n";
    return false;
  }
  return true;
}

// S/MIME-signs `xml` with the CA into `p7s` (the form DDS Security reads).
bool SignWithCa(const Pki& pki, const fs::path& xml, const fs::path& p7s) {
  return Openssl({"smime",
                  "-sign",
                  "-text",
                  "-in",
                  xml.string(),
                  "-out",
                  p7s.string(),
                  "-signer",
                  dds::CaCertificate(pki.dir).string(),
                  "-inkey",
                  dds::CaKey(pki.dir).string()},
                 p7s.string());
}

bool MakeCa(const Pki& pki) {
  const fs::path key = dds::CaKey(pki.dir);
  fs::create_directories(key.parent_path());
  if (!Openssl({"ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", key.string()},
               key.string())) {
    return false;
  }
  fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write);
  return Openssl({"req",
                  "-x509",
                  "-new",
                  "-sha256",
                  "-key",
                  key.string(),
                  "-days",
                  std::to_string(pki.days),
                  "-subj",
                  "/O=LargeVolumeTRACK/CN=LVT lab CA",
                  "-out",
                  dds::CaCertificate(pki.dir).string()},
                 dds::CaCertificate(pki.dir).string());
}

bool MakeGovernance(const Pki& pki) {
  const fs::path xml = pki.dir / "governance.xml";
  return WriteText(xml, dds::GovernanceXml(pki.dds_domain)) &&
         SignWithCa(pki, xml, dds::SignedGovernance(pki.dir));
}

bool IssueIdentity(const Pki& pki, const std::string& identity) {
  const std::optional<dds::TopicGrant> grant = dds::GrantFor(identity);
  const dds::SecurityFiles files = dds::IdentityFiles(pki.dir, identity);
  const fs::path folder = files.identity_certificate.parent_path();
  fs::create_directories(folder);
  const fs::path csr = folder / "cert.csr";
  // Identity keys are read by the service's own user (lvt under systemd): owner and group.
  const bool made = Openssl({"ecparam",
                             "-name",
                             "prime256v1",
                             "-genkey",
                             "-noout",
                             "-out",
                             files.private_key.string()},
                            files.private_key.string()) &&
                    Openssl({"req",
                             "-new",
                             "-key",
                             files.private_key.string(),
                             "-subj",
                             dds::SubjectForOpenssl(identity),
                             "-out",
                             csr.string()},
                            csr.string()) &&
                    Openssl({"x509",
                             "-req",
                             "-sha256",
                             "-in",
                             csr.string(),
                             "-CA",
                             dds::CaCertificate(pki.dir).string(),
                             "-CAkey",
                             dds::CaKey(pki.dir).string(),
                             "-CAcreateserial",
                             "-CAserial",
                             (pki.dir / "ca" / "serial").string(),
                             "-days",
                             std::to_string(pki.days),
                             "-out",
                             files.identity_certificate.string()},
                            files.identity_certificate.string());
  if (!made) return false;
  fs::permissions(files.private_key,
                  fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  // Under systemd the services run as the `lvt` user (deploy/systemd/lvt.sysusers.conf): give
  // its group the key where that group exists (root only can; otherwise chgrp by hand).
  if (const group* lvt_group = getgrnam("lvt")) {
    if (chown(files.private_key.c_str(), static_cast<uid_t>(-1), lvt_group->gr_gid) != 0) {
      std::cerr << "lvt pki: " << files.private_key.string()
                << ": cannot give it to group lvt (run as root, or chgrp lvt it)\n";
    }
  }
  fs::remove(csr);
  const auto now = std::chrono::system_clock::now();
  const fs::path xml = folder / "permissions.xml";
  const std::string text = dds::PermissionsXml(identity,
                                               *grant,
                                               pki.dds_domain,
                                               UtcTime(now - std::chrono::hours(24)),
                                               UtcTime(now + std::chrono::hours(24) * pki.days));
  return WriteText(xml, text) && SignWithCa(pki, xml, files.permissions);
}

// Every identity a lab runs: its services, each unit's two, the calibrator and operator.
std::vector<std::string> LabIdentities(const config::LabConfig& lab) {
  std::vector<std::string> names = {"labsim", "tracker", "recorder", "calibrator", "operator"};
  for (const config::UnitConfig& unit : lab.units) {
    names.push_back(dds::IdentityName("camera_gateway", unit.id, true));
    names.push_back(dds::IdentityName("mirror_controller", unit.id, true));
  }
  return names;
}

std::optional<Pki> Open(const PkiArgs& args, std::vector<std::string>* lab_identities) {
  const config::ConfigResult loaded = config::LoadLabConfig(args.lab);
  if (!loaded.usable()) {
    std::cerr << loaded.ErrorText() << "\nlvt pki: the lab config has errors\n";
    return std::nullopt;
  }
  Pki pki;
  pki.dir = !args.dir.empty() ? fs::path(args.dir) : loaded.config->security.pki_dir;
  if (pki.dir.empty()) {
    std::cerr << "lvt pki: " << args.lab
              << " has no [lab.security] section: add one (mode = \"secure\", pki_dir = "
                 "\"pki\") or give --dir\n";
    return std::nullopt;
  }
  pki.dds_domain = loaded.config->dds_domain;
  pki.days = args.days;
  if (lab_identities) *lab_identities = LabIdentities(*loaded.config);
  return pki;
}

bool IssueAll(const Pki& pki, const std::vector<std::string>& identities, bool force) {
  for (const std::string& identity : identities) {
    if (!dds::IsValidIdentityName(identity) || !dds::GrantFor(identity)) {
      std::cerr << "lvt pki: \"" << identity
                << "\" is no identity of a lab: use labsim, tracker, recorder, calibrator, "
                   "operator, camera_gateway-<unit> or mirror_controller-<unit>\n";
      return false;
    }
    const fs::path cert = dds::IdentityFiles(pki.dir, identity).identity_certificate;
    if (fs::exists(cert) && !force) {
      std::cerr << "lvt pki: " << cert.string()
                << " exists; --force issues it again (the old one stays valid until it "
                   "expires: DDS Security has no revocation)\n";
      return false;
    }
    if (!IssueIdentity(pki, identity)) return false;
    std::cout << "issued " << identity << "  (" << cert.parent_path().string() << ")\n";
  }
  return true;
}

int Init(const PkiArgs& args) {
  std::vector<std::string> identities;
  const std::optional<Pki> pki = Open(args, &identities);
  if (!pki) return 2;
  if (fs::exists(dds::CaCertificate(pki->dir)) && !args.force) {
    std::cerr << "lvt pki: " << dds::CaCertificate(pki->dir).string()
              << " exists: this lab has a PKI. `lvt pki issue` adds identities; --force makes "
                 "a new CA, which invalidates every identity issued by the old one\n";
    return 2;
  }
  if (!MakeCa(*pki) || !MakeGovernance(*pki)) return 1;
  std::cout << "lab CA and governance in " << pki->dir.string() << "\n";
  if (!IssueAll(*pki, identities, /*force=*/true)) return 1;
  std::cout << "PKI ready: " << identities.size() << " identities for DDS domain "
            << pki->dds_domain << ", valid " << pki->days
            << " days. Keep ca/key.pem off the lab machines (docs/operations.md)\n";
  return 0;
}

int Issue(const PkiArgs& args) {
  const std::optional<Pki> pki = Open(args, nullptr);
  if (!pki) return 2;
  if (!fs::exists(dds::CaKey(pki->dir))) {
    std::cerr << "lvt pki: no CA key at " << dds::CaKey(pki->dir).string()
              << ": run `lvt pki init` first, or issue on the machine that keeps the CA\n";
    return 2;
  }
  return IssueAll(*pki, args.identities, args.force) ? 0 : 1;
}

// Verifies what a participant would be refused for, one line per identity.
int Check(const PkiArgs& args) {
  std::vector<std::string> identities;
  const std::optional<Pki> pki = Open(args, &identities);
  if (!pki) return 2;
  const std::string ca = dds::CaCertificate(pki->dir).string();
  const auto verify_signed = [&](const fs::path& p7s) {
    return Openssl({"smime", "-verify", "-in", p7s.string(), "-CAfile", ca, "-out", "/dev/null"},
                   "a verification of " + p7s.string());
  };
  int bad = 0;
  if (!verify_signed(dds::SignedGovernance(pki->dir))) ++bad;
  for (const std::string& identity : identities) {
    const dds::SecurityFiles files = dds::IdentityFiles(pki->dir, identity);
    std::string verdict = "ok";
    if (const auto missing = dds::MissingSecurityFile(files)) {
      verdict = "missing " + *missing + " (lvt pki issue --lab " + args.lab + " " + identity + ")";
    } else if (!Openssl({"verify", "-CAfile", ca, files.identity_certificate.string()},
                        "a verification of " + files.identity_certificate.string())) {
      verdict = "certificate not signed by the lab CA, or expired";
    } else if (!verify_signed(files.permissions)) {
      verdict = "permissions not signed by the lab CA (edited after signing?)";
    }
    if (verdict != "ok") ++bad;
    std::cout << identity << ": " << verdict << "\n";
  }
  std::cout << (bad == 0 ? "PKI good: " : "PKI has problems: ") << identities.size()
            << " identities checked, " << bad << " bad\n";
  return bad == 0 ? 0 : 1;
}

void AddCommon(CLI::App& sub, const std::shared_ptr<PkiArgs>& args) {
  sub.add_option("--lab", args->lab, "lab config file (TOML)")->required();
  sub.add_option("--dir", args->dir, "the PKI folder (default: [lab.security] pki_dir)");
}

}  // namespace
}  // namespace lvt::cli

LVT_REGISTER_COMMAND(pki, [](CLI::App& app) {
  app.description("the lab's DDS Security PKI: CA, governance, identities (docs/operations.md)");
  app.require_subcommand(1);
  auto args = std::make_shared<lvt::cli::PkiArgs>();
  const auto days = [&](CLI::App* sub, const char* what) {
    sub->add_option("--days", args->days, what)
        ->check(lvt::runtime::IntegerIn(1, 36500, "give days, e.g. the default 3650"));
  };
  CLI::App* init = app.add_subcommand("init", "a new CA, the governance and every lab identity");
  lvt::cli::AddCommon(*init, args);
  days(init, "validity of CA, certificates and permissions");
  init->add_flag("--force", args->force, "replace an existing CA (invalidates old identities)");
  CLI::App* issue = app.add_subcommand("issue", "issue identities (e.g. a new unit's two)");
  lvt::cli::AddCommon(*issue, args);
  issue->add_option("identity", args->identities, "e.g. camera_gateway-3 mirror_controller-3")
      ->required();
  days(issue, "validity of certificate and permissions");
  issue->add_flag("--force", args->force, "issue again an identity that exists");
  CLI::App* check = app.add_subcommand("check", "verify every identity against the lab CA");
  lvt::cli::AddCommon(*check, args);
  return [=]() {
    if (init->parsed()) return lvt::cli::Init(*args);
    if (issue->parsed()) return lvt::cli::Issue(*args);
    return lvt::cli::Check(*args);
  };
});
