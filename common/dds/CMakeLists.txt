# lvt::dds: typed RAII wrappers over the Cyclone DDS C API, the QoS profiles, status events,
# raw CDR, the ServiceStatus helpers and DDS Security's identities and grants. The only
# library besides runtime that talks DDS. It is transport only: it knows the generated types, not the domain types (those conversions
# are in common/wire), so it links nothing of ours but lvt::idl.
lvt_add_library(NAME dds
  SOURCES
    status.cpp
    qos.cpp
    events.cpp
    entities.cpp
    cdr.cpp
    profile.cpp
    security.cpp
    service_status.cpp
  PUBLIC_LIBS lvt::idl CycloneDDS::ddsc)
# The default profile is found in the source tree (deploy/cyclonedds/loopback.xml).
set_source_files_properties(profile.cpp PROPERTIES
  COMPILE_DEFINITIONS "LVT_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\"")
