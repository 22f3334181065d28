# lvt-recorder (issue 13, docs/recording.md). DDS domains 125-129.
lvt_add_test(NAME recorder/sink SOURCES sink_test.cpp LIBS recorder_core lvt::recording TIMEOUT 120)

# The recorder as a process: the test publishes, lvt-recorder records (domains 125-127).
lvt_add_test(NAME recorder/service SOURCES service_test.cpp
  LIBS lvt::recording lvt::runtime nlohmann_json::nlohmann_json TIMEOUT 300 REAL_TIME)
target_include_directories(test_recorder_service PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_recorder_service lvt-recorder lvt)
# Its load test measures the recorder's CPU and judges that nothing is lost at 8000
# messages/s with the lab's writer QoS: it runs alone, so that the figure is the recorder's
# and not that of a CPU-bound test beside it (ctest -j2).
set_tests_properties(recorder/service PROPERTIES RUN_SERIAL TRUE)
# Foxglove's decoder (tests/recording/foxglove): its packages are installed into the build tree
# by the fixture recorder/foxglove_packages; without node the comparison is skipped.
find_program(LVT_NODE node)
if(LVT_NODE)
  set(LVT_FOXGLOVE_DIR ${CMAKE_BINARY_DIR}/foxglove)
  foreach(f package.json package-lock.json decode_mcap.mjs)
    configure_file(${PROJECT_SOURCE_DIR}/tests/recording/foxglove/${f} ${LVT_FOXGLOVE_DIR}/${f} COPYONLY)
  endforeach()
  add_test(NAME recorder/foxglove_packages
    COMMAND sh -c "test -d node_modules || npm ci --no-audit --no-fund --loglevel=error"
    WORKING_DIRECTORY ${LVT_FOXGLOVE_DIR})
  set_tests_properties(recorder/foxglove_packages PROPERTIES
    FIXTURES_SETUP foxglove TIMEOUT 300 LABELS recorder)
  set_tests_properties(recorder/service PROPERTIES FIXTURES_REQUIRED foxglove)
  set_property(TEST recorder/service APPEND PROPERTY
    ENVIRONMENT "LVT_FOXGLOVE_DECODER=${LVT_FOXGLOVE_DIR}/decode_mcap.mjs;LVT_NODE=${LVT_NODE}")
endif()

# build/bin/bench_recorder: messages/s and MB/s of the disk side beside the raw disk rate.
lvt_add_benchmark(NAME recorder SOURCES bench_recorder.cpp LIBS recorder_core)
