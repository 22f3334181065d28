#include "dds/security.h"

#include <unistd.h>

#include <algorithm>
#include <sstream>

#include "dds/topics.h"

namespace lvt::dds {

namespace fs = std::filesystem;

std::string IdentityName(std::string_view service, int instance, bool per_unit) {
  std::string name(service);
  if (per_unit) name += "-" + std::to_string(instance);
  return name;
}

SecurityFiles IdentityFiles(const fs::path& pki_dir, std::string_view identity) {
  const fs::path own = pki_dir / "identities" / std::string(identity);
  SecurityFiles files;
  files.identity_ca = CaCertificate(pki_dir);
  files.permissions_ca = CaCertificate(pki_dir);
  files.governance = SignedGovernance(pki_dir);
  files.identity_certificate = own / "cert.pem";
  files.private_key = own / "key.pem";
  files.permissions = own / "permissions.p7s";
  return files;
}

fs::path CaCertificate(const fs::path& pki_dir) { return pki_dir / "ca" / "cert.pem"; }
fs::path CaKey(const fs::path& pki_dir) { return pki_dir / "ca" / "key.pem"; }
fs::path SignedGovernance(const fs::path& pki_dir) { return pki_dir / "governance.p7s"; }

std::optional<std::string> MissingSecurityFile(const SecurityFiles& files) {
  const std::pair<const char*, const fs::path*> named[] = {
      {"identity CA certificate", &files.identity_ca},
      {"identity certificate", &files.identity_certificate},
      {"private key", &files.private_key},
      {"permissions CA certificate", &files.permissions_ca},
      {"governance", &files.governance},
      {"permissions", &files.permissions},
  };
  for (const auto& [what, path] : named) {
    if (access(path->c_str(), R_OK) != 0) return std::string(what) + " " + path->string();
  }
  return std::nullopt;
}

namespace {

std::vector<std::string> AllTopics() {
  std::vector<std::string> names;
  ForEachTopicType([&]<typename T>() { names.emplace_back(TopicTraits<T>::kName); });
  return names;
}

// Who writes and who reads each topic: docs/topics.md's table, as grants.
TopicGrant GrantForRole(std::string_view role) {
  if (role == "labsim") {
    return {{"CameraRaw", "EncoderSample", "RigState", "GroundTruth", "ServiceStatus"},
            {"ServoCommand", "RigCommand", "ServiceStatus"}};
  }
  if (role == "camera_gateway") {
    return {{"CameraFrame", "ServiceStatus"}, {"CameraRaw", "UnitCalibration", "ServiceStatus"}};
  }
  if (role == "mirror_controller") {
    return {{"MirrorState", "ServoCommand", "ServiceStatus"},
            {"EncoderSample",
             "CameraFrame",
             "Markers3D",
             "MirrorCommand",
             "UnitCalibration",
             "ServiceStatus"}};
  }
  if (role == "tracker") {
    return {{"Markers3D", "RigidBodyPose", "ServiceStatus"},
            {"CameraFrame", "MirrorState", "UnitCalibration", "ServiceStatus"}};
  }
  if (role == "recorder") return {{"ServiceStatus"}, AllTopics()};
  if (role == "calibrator") {
    return {{"MirrorCommand", "RigCommand", "UnitCalibration", "ServiceStatus"}, AllTopics()};
  }
  if (role == kOperatorIdentity) {
    return {{"MirrorCommand", "RigCommand", "UnitCalibration"}, AllTopics()};
  }
  return {};
}

bool IsUnitNumber(std::string_view text) {
  return !text.empty() && text.size() <= 5 &&
         std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

bool IsValidIdentityName(std::string_view identity) {
  return !identity.empty() && identity.size() <= 64 &&
         std::all_of(identity.begin(), identity.end(), [](char c) {
           return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
         });
}

std::optional<TopicGrant> GrantFor(std::string_view identity) {
  for (std::string_view per_unit : {"camera_gateway", "mirror_controller"}) {
    if (identity.size() > per_unit.size() + 1 && identity.substr(0, per_unit.size()) == per_unit &&
        identity[per_unit.size()] == '-' && IsUnitNumber(identity.substr(per_unit.size() + 1))) {
      return GrantForRole(per_unit);
    }
  }
  for (std::string_view single : {"labsim", "tracker", "recorder", "calibrator", "operator"}) {
    if (identity == single) return GrantForRole(single);
  }
  return std::nullopt;
}

std::string SubjectForOpenssl(std::string_view identity) {
  return "/O=LargeVolumeTRACK/CN=" + std::string(identity);
}

std::string SubjectForPermissions(std::string_view identity) {
  return "CN=" + std::string(identity) + ",O=LargeVolumeTRACK";
}

namespace {

constexpr const char* kXmlHead =
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
    "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/";

void WriteTopics(std::ostringstream& out, const char* kind, const std::vector<std::string>& list) {
  if (list.empty()) return;
  out << "        <" << kind << "><topics>";
  for (const std::string& topic : list) out << "<topic>" << topic << "</topic>";
  out << "</topics></" << kind << ">\n";
}

}  // namespace

std::string GovernanceXml(int dds_domain) {
  std::ostringstream out;
  out << kXmlHead << "omg_shared_ca_governance.xsd\">\n"
      << "  <domain_access_rules>\n    <domain_rule>\n"
      << "      <domains><id>" << dds_domain << "</id></domains>\n"
      << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
      << "      <enable_join_access_control>true</enable_join_access_control>\n"
      << "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
      << "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
      // Payloads are encrypted per topic below; encrypting whole RTPS messages as well
      // would do the work twice.
      << "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
      << "      <topic_access_rules>\n        <topic_rule>\n"
      << "          <topic_expression>*</topic_expression>\n"
      << "          <enable_discovery_protection>true</enable_discovery_protection>\n"
      << "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
      << "          <enable_read_access_control>true</enable_read_access_control>\n"
      << "          <enable_write_access_control>true</enable_write_access_control>\n"
      << "          <metadata_protection_kind>SIGN</metadata_protection_kind>\n"
      << "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
      << "        </topic_rule>\n      </topic_access_rules>\n"
      << "    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
  return out.str();
}

std::string PermissionsXml(std::string_view identity,
                           const TopicGrant& grant,
                           int dds_domain,
                           const std::string& not_before,
                           const std::string& not_after) {
  std::ostringstream out;
  out << kXmlHead << "omg_shared_ca_permissions.xsd\">\n"
      << "  <permissions>\n    <grant name=\"" << identity << "\">\n"
      << "      <subject_name>" << SubjectForPermissions(identity) << "</subject_name>\n"
      << "      <validity><not_before>" << not_before << "</not_before><not_after>" << not_after
      << "</not_after></validity>\n"
      << "      <allow_rule>\n"
      << "        <domains><id>" << dds_domain << "</id></domains>\n";
  WriteTopics(out, "publish", grant.publish);
  WriteTopics(out, "subscribe", grant.subscribe);
  out << "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n"
      << "  </permissions>\n</dds>\n";
  return out.str();
}

}  // namespace lvt::dds
