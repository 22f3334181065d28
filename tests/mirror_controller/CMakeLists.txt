# Mirror controller tests (issue 6). The core and closed-loop tests use no DDS; the service
# test starts lvt-labsim and lvt-mirror-controller as processes in DDS domains 85-89; the
# calibration test runs lvt-mirror-controller alone in domain 124.
if(TARGET mirror_controller_core)
  lvt_add_test(NAME mirror_controller/core SOURCES core_test.cpp state_cadence_test.cpp
    LIBS mirror_controller_core lvt::sim lvt::evaluation TIMEOUT 60)
  target_include_directories(test_mirror_controller_core PRIVATE ${PROJECT_SOURCE_DIR}/tests/sim)
  lvt_add_test(NAME mirror_controller/closed_loop SOURCES closed_loop_test.cpp
    LIBS mirror_controller_core lvt::sim lvt::evaluation TIMEOUT 300)
  target_include_directories(test_mirror_controller_closed_loop
    PRIVATE ${PROJECT_SOURCE_DIR}/tests/sim)
endif()
if(TARGET lvt-mirror-controller AND TARGET lvt-labsim)
  lvt_add_test(NAME mirror_controller/service SOURCES service_test.cpp LIBS lvt::runtime TIMEOUT 120
    REAL_TIME)
  target_include_directories(test_mirror_controller_service
    PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
  add_dependencies(test_mirror_controller_service lvt-mirror-controller lvt-labsim)
endif()
# The controller's calibration feed as a process (DDS domain 124, no labsim needed).
if(TARGET lvt-mirror-controller)
  lvt_add_test(NAME mirror_controller/calibration SOURCES calibration_test.cpp
    LIBS lvt::runtime lvt::wire TIMEOUT 90)
  target_include_directories(test_mirror_controller_calibration
    PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
  add_dependencies(test_mirror_controller_calibration lvt-mirror-controller)
endif()
# A debug aid, not a test: writes the virtual lab's GroundTruth per unit as CSV next to a live
# run (docs/mirror-controller.md, "Trace").
if(TARGET lvt::dds)
  add_executable(mirror-truth-monitor truth_monitor.cpp)
  target_link_libraries(mirror-truth-monitor PRIVATE lvt::dds CLI11::CLI11 Eigen3::Eigen)
  lvt_set_warnings(mirror-truth-monitor)
endif()
