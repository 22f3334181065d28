// How an `lvt` command joins a running lab's DDS domain: the lab's Cyclone profile (unless
// CYCLONEDDS_URI is set) and, in a secure lab, the operator identity (docs/operations.md,
// "Securing a lab"). One place, so every command that talks to a lab does it the same way.
#pragma once

#include <memory>
#include <string>

#include "config/lab_config.h"
#include "dds/entities.h"

namespace lvt::cli {

// file:// URI of the lab's cyclonedds_profile; empty when the lab names none.
std::string LabProfileUri(const config::LabConfig& lab);

// A participant in `domain` as the lab's operator; null with `error` set (naming the missing
// credential and the command that makes it) when a secure lab's operator files are missing.
// Throws what dds::Participant throws (DDS Security refusing the identity).
std::unique_ptr<dds::Participant> OperatorParticipant(const config::LabConfig& lab,
                                                      int domain,
                                                      std::string& error);

}  // namespace lvt::cli
