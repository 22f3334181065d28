# lvt::wire: the sample <-> domain conversions of the topics that have a domain type, over
# the transport (lvt::dds) and the file formats (lvt::io): a unit calibration as the services
# hold it (wire/unit_calibration.h), and the calibration feed every service that takes
# calibrations uses (wire/calibration_feed.h: the unit check, newer versions only, refusals
# counted on the service's registry and logged). The tracker's frame and solution conversions
# need the tracker's types and live beside them (services/tracker/tracker_wire.h,
# docs/architecture.md). The runtime does not link this layer, so a service without
# calibrations (lvt-labsim) links neither the calibration library nor Ceres.
lvt_add_library(NAME wire
  SOURCES
    unit_calibration.cpp
    calibration_feed.cpp
  PUBLIC_LIBS lvt::dds lvt::io lvt::geometry
  PRIVATE_LIBS spdlog::spdlog prometheus-cpp::core)
