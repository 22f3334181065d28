// Where the project's Cyclone DDS profiles live, so every tool defaults to loopback.
#pragma once

#include <string>

namespace lvt::dds {

// file:// URI of deploy/cyclonedds/loopback.xml in the source tree this was built from.
std::string LoopbackProfileUri();

// The configuration a participant should be created with: empty when CYCLONEDDS_URI is set
// (Cyclone reads it itself), else `lab_profile_uri` if given, else LoopbackProfileUri().
// Nothing ever falls back to Cyclone's built-in default, which would use the LAN.
std::string ChooseProfile(const std::string& lab_profile_uri = {});

}  // namespace lvt::dds
