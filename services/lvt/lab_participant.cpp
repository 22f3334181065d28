#include "lab_participant.h"

#include <filesystem>
#include <optional>

#include "dds/profile.h"
#include "dds/security.h"

namespace lvt::cli {

std::string LabProfileUri(const config::LabConfig& lab) {
  if (lab.cyclonedds_profile.empty()) return {};
  return "file://" + std::filesystem::absolute(lab.cyclonedds_profile).lexically_normal().string();
}

std::unique_ptr<dds::Participant> OperatorParticipant(const config::LabConfig& lab,
                                                      int domain,
                                                      std::string& error) {
  std::optional<dds::SecurityFiles> security;
  if (lab.security.secure) {
    security = dds::IdentityFiles(lab.security.pki_dir, dds::kOperatorIdentity);
    if (const auto missing = dds::MissingSecurityFile(*security)) {
      error = "secure lab, but the operator identity's " + *missing +
              " is missing or unreadable (lvt pki issue --lab " + lab.path.string() + " operator)";
      return nullptr;
    }
  }
  return std::make_unique<dds::Participant>(
      domain, dds::ChooseProfile(LabProfileUri(lab)), security ? &*security : nullptr);
}

}  // namespace lvt::cli
