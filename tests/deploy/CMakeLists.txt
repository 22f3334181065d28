# What `lvt install` puts on a lab machine (issue 16, docs/operations.md "systemd").
if(TARGET lvt)
  add_test(NAME deploy/install
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh $<TARGET_FILE:lvt>)
  set_tests_properties(deploy/install PROPERTIES TIMEOUT 120 LABELS deploy)
endif()
# The shipped Prometheus configuration and dashboard against the real server scraping a demo.
lvt_add_test(NAME deploy/prometheus SOURCES prometheus_test.cpp
  LIBS lvt::runtime nlohmann_json::nlohmann_json TIMEOUT 300 REAL_TIME)
target_include_directories(test_deploy_prometheus PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_deploy_prometheus lvt lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker lvt-recorder)
# A secure lab (DDS Security, `lvt pki`) against participants with and without credentials.
add_executable(lvt_dds_probe dds_probe.cpp)
target_link_libraries(lvt_dds_probe PRIVATE lvt::dds)
set_target_properties(lvt_dds_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
lvt_set_warnings(lvt_dds_probe)
lvt_add_test(NAME deploy/security SOURCES security_test.cpp
  LIBS lvt::runtime lvt::dds TIMEOUT 600 REAL_TIME)
target_include_directories(test_deploy_security PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_deploy_security lvt_dds_probe lvt lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker lvt-recorder)
# Two lab hosts as network namespaces joined by a veth pair (needs root; skipped otherwise).
lvt_add_test(NAME deploy/two_hosts SOURCES two_hosts_test.cpp
  LIBS lvt::runtime TIMEOUT 900 REAL_TIME)
target_include_directories(test_deploy_two_hosts PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_deploy_two_hosts lvt_dds_probe lvt lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker lvt-recorder)
# Real time with 4 simulated units: alone, so a neighbour's load does not blur the cut.
set_tests_properties(deploy/two_hosts PROPERTIES RUN_SERIAL TRUE)
# sd_notify of every real service (READY, WATCHDOG, STOPPING).
lvt_add_test(NAME deploy/notify SOURCES notify_test.cpp LIBS lvt::runtime TIMEOUT 300 REAL_TIME)
target_include_directories(test_deploy_notify PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_deploy_notify lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker lvt-recorder)
