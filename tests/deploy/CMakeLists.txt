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
