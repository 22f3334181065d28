lvt_add_test(NAME io/calibration_data SOURCES calibration_data_test.cpp LIBS lvt::io TIMEOUT 60)
lvt_add_test(NAME io/unit_calibration SOURCES unit_calibration_test.cpp
  LIBS lvt::io nlohmann_json::nlohmann_json TIMEOUT 60)
lvt_add_test(NAME io/motion_export SOURCES motion_export_test.cpp c3d_test_reader.cpp
  LIBS lvt::io TIMEOUT 60)
