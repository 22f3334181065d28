# Wire-adapter tests (common/wire): conversions and the calibration feed, no DDS participant.
lvt_add_test(NAME wire/unit_calibration SOURCES unit_calibration_test.cpp LIBS lvt::wire TIMEOUT 60)
