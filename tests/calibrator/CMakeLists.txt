# lvt-calibrator (issue 15, docs/calibrator.md). DDS domains 135-139.
lvt_add_test(NAME calibrator/plan SOURCES plan_test.cpp LIBS calibrator_core nlohmann_json::nlohmann_json TIMEOUT 60)
target_include_directories(test_calibrator_plan PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)

# `lvt calibrate` with real processes: the virtual lab, gateways, controllers and the
# calibrator over DDS (domains 135-137).
lvt_add_test(NAME calibrator/service SOURCES service_test.cpp
  LIBS lvt::runtime lvt::io nlohmann_json::nlohmann_json TIMEOUT 900 REAL_TIME)
target_include_directories(test_calibrator_service PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_calibrator_service lvt lvt-calibrator lvt-labsim lvt-camera-gateway
  lvt-mirror-controller)
