# Wire-adapter tests (common/wire): conversions and the calibration feed, no DDS participant.
lvt_add_test(NAME wire/unit_calibration SOURCES unit_calibration_test.cpp LIBS lvt::wire TIMEOUT 60)
lvt_add_test(NAME wire/calibration_feed SOURCES calibration_feed_test.cpp
  LIBS lvt::wire spdlog::spdlog prometheus-cpp::core TIMEOUT 60)
