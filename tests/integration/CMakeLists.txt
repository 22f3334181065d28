# End-to-end tests of the `lvt` tool on the virtual lab (DDS domain ids 80-89 if any need DDS).
lvt_add_test(NAME integration/demo_static
  SOURCES demo_static_test.cpp
  LIBS nlohmann_json::nlohmann_json
  TIMEOUT 600)
# The test runs build/bin/lvt, so it must exist and be current.
add_dependencies(test_integration_demo_static lvt)
