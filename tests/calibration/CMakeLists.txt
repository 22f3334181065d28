# Tests and benchmarks of lvt::calibration (ctest -R calibration/).
lvt_add_test(NAME calibration/floor_plane SOURCES test_floor_plane.cpp LIBS lvt::calibration TIMEOUT 60)
lvt_add_test(NAME calibration/dlt SOURCES test_dlt.cpp
  LIBS lvt::calibration nlohmann_json::nlohmann_json TIMEOUT 60)
lvt_add_test(NAME calibration/mirror_model SOURCES test_mirror_model.cpp
  LIBS lvt::calibration TIMEOUT 60)
lvt_add_test(NAME calibration/resection SOURCES test_resection.cpp
  LIBS lvt::calibration TIMEOUT 120)
lvt_add_test(NAME calibration/lvt_calibration SOURCES test_lvt_calibration.cpp
  LIBS lvt::calibration TIMEOUT 300)
lvt_add_benchmark(NAME lvt_calibration SOURCES bench_lvt_calibration.cpp LIBS lvt::calibration)
if(TARGET lvt)
  lvt_add_test(NAME calibration/cli SOURCES test_cli.cpp
    LIBS lvt::photogrammetry nlohmann_json::nlohmann_json TIMEOUT 300)
  add_dependencies(test_calibration_cli lvt)
endif()
lvt_add_test(NAME calibration/internal_calibration SOURCES test_internal_calibration.cpp
  LIBS lvt::calibration TIMEOUT 120)
lvt_add_test(NAME calibration/accuracy_tables SOURCES test_accuracy_tables.cpp
  LIBS lvt::calibration TIMEOUT 120)
lvt_add_test(NAME calibration/intensity_bias SOURCES test_intensity_bias.cpp
  LIBS lvt::calibration lvt::sim lvt::config TIMEOUT 300)
lvt_add_test(NAME calibration/lvt_virtual_lab SOURCES test_lvt_virtual_lab.cpp
  LIBS lvt::calibration lvt::sim lvt::photogrammetry lvt::evaluation TIMEOUT 300)
