# Runtime tests. Fixture services publish ServiceStatus over DDS on the loopback profile, in
# the runtime's domain ids: service_process 35, launcher 36-38.
# The fixture programs live in tests/fixtures (tests/CMakeLists.txt does not list that
# folder, so it is added from here, once).
if(NOT TARGET lvt-fixture-service)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../fixtures ${CMAKE_BINARY_DIR}/tests/fixtures)
endif()

lvt_add_test(NAME runtime/launch_plan SOURCES launch_plan_test.cpp LIBS lvt::runtime TIMEOUT 60)
lvt_add_test(NAME runtime/core SOURCES core_test.cpp LIBS lvt::runtime TIMEOUT 60)

lvt_add_test(NAME runtime/service_process SOURCES service_process_test.cpp LIBS lvt::runtime TIMEOUT 120
  REAL_TIME)
add_dependencies(test_runtime_service_process lvt-fixture-service lvt-fixture-unit)

lvt_add_test(NAME runtime/launcher SOURCES launcher_test.cpp LIBS lvt::runtime TIMEOUT 180 REAL_TIME)
add_dependencies(test_runtime_launcher lvt lvt-fixture-service lvt-fixture-unit)

# GCC 12 reports a false -Wmaybe-uninitialized inside <regex> when built with sanitizers.
if(LVT_SANITIZE)
  foreach(target test_runtime_launch_plan test_runtime_core test_runtime_service_process
                 test_runtime_launcher)
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endforeach()
endif()
