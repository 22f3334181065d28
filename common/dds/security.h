// DDS Security for a lab (OMG DDS Security 1.1, Cyclone's builtin plugins): who each
// participant is, which files prove it, and what it may publish and subscribe.
//
// A secure lab has one folder, the PKI (`lvt pki init`, services/lvt/cmd_pki.cpp):
//   ca/cert.pem, ca/key.pem          the lab CA: signs identities, governance, permissions
//   governance.xml, governance.p7s   one document for every participant (S/MIME, signed)
//   identities/<identity>/cert.pem, key.pem, permissions.xml, permissions.p7s
// An identity is a service and, for per-unit services, the unit: `tracker`,
// `camera_gateway-1`, `mirror_controller-2`; people and command-line tools use `operator`.
// The grants are least privilege (docs/operations.md, "Securing a lab"): a participant may
// create only the topics it reads or writes, so a camera gateway's identity cannot even
// create MirrorCommand, and only the calibrator and the operator may command mirrors, the
// rig or a calibration.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace lvt::dds {

// The files a secure participant is created with (Cyclone's dds.sec.* properties).
struct SecurityFiles {
  std::filesystem::path identity_ca;
  std::filesystem::path identity_certificate;
  std::filesystem::path private_key;
  std::filesystem::path permissions_ca;
  std::filesystem::path governance;
  std::filesystem::path permissions;
};

// The identity of a service instance: the service name, and "-<unit>" for per-unit ones.
std::string IdentityName(std::string_view service, int instance, bool per_unit);
// The identity people and `lvt` commands use.
inline constexpr std::string_view kOperatorIdentity = "operator";

// Where the PKI folder keeps an identity's files (layout above).
SecurityFiles IdentityFiles(const std::filesystem::path& pki_dir, std::string_view identity);
std::filesystem::path CaCertificate(const std::filesystem::path& pki_dir);
std::filesystem::path CaKey(const std::filesystem::path& pki_dir);
std::filesystem::path SignedGovernance(const std::filesystem::path& pki_dir);  // every identity's

// The first file that is missing or unreadable, as "permissions /path/..."; nullopt if all
// are there. Checked before Cyclone sees them, so the error names the file.
std::optional<std::string> MissingSecurityFile(const SecurityFiles& files);

// What an identity may do. Topic names as on the wire (common/dds/topics.h).
struct TopicGrant {
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
};
// nullopt for a name that is no known role: labsim, camera_gateway-<unit>,
// mirror_controller-<unit>, tracker, recorder, calibrator, operator.
std::optional<TopicGrant> GrantFor(std::string_view identity);
// Identity names are [a-z0-9_-], 1..64 characters: they go into file names and X.509 names.
bool IsValidIdentityName(std::string_view identity);

// X.509 subject of an identity's certificate, in openssl's "-subj" form and as the
// permissions document writes it (no spaces after commas: Cyclone 0.10 compares the text).
std::string SubjectForOpenssl(std::string_view identity);
std::string SubjectForPermissions(std::string_view identity);

// The governance document: unauthenticated participants refused, joining checked against
// permissions, discovery and liveliness encrypted, every topic access-controlled, payloads
// encrypted and submessages signed; for the lab's one DDS domain (Cyclone 0.10 cannot parse
// a range reaching past 230, so "all domains" is not even expressible).
std::string GovernanceXml(int dds_domain);
// An identity's permissions document for one DDS domain; times as "2026-12-18T00:00:00".
std::string PermissionsXml(std::string_view identity,
                           const TopicGrant& grant,
                           int dds_domain,
                           const std::string& not_before,
                           const std::string& not_after);

}  // namespace lvt::dds
