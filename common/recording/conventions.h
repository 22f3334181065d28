// What the project's MCAP recordings hold beyond the container (docs/recording.md): the names
// of the metadata records and channel metadata keys, shared by the recorder that writes them
// and the tools that read them (replay, `lvt track`, `lvt export`, `lvt record`).
#pragma once

namespace lvt::recording {

// Header profile of a recording made by this project.
inline constexpr const char* kProfile = "lvt";
// Schema and message encodings: the topic's self-contained IDL, and the sample's CDR bytes as
// they came off the wire (4-byte encapsulation header included).
inline constexpr const char* kSchemaEncoding = "omgidl";
inline constexpr const char* kMessageEncoding = "cdr";

// Channel metadata: the topic's QoS profile (dds::ProfileName).
inline constexpr const char* kChannelQosProfileKey = "qos_profile";

// Metadata written when a file is opened: who recorded what (lab name, config hash, software
// version, host, start time, file index of a rotated recording).
inline constexpr const char* kSessionMetadata = "lvt.session";
// Metadata written when a file is opened: the lab config the services ran with, verbatim
// (key "text", and "path"), so offline tracking and exports know the lab's bodies and units.
inline constexpr const char* kLabConfigMetadata = "lvt.lab_config";
// Metadata written when a file is closed: per topic "<topic>.messages" (in this file) and
// "<topic>.lost" (for the session so far: DDS sample-lost + sample-rejected + dropped by the
// recorder), and "complete" = "true". A file without it was cut off (crash): its counts are
// in the Statistics record a repair rebuilds.
inline constexpr const char* kTotalsMetadata = "lvt.recording";

}  // namespace lvt::recording
