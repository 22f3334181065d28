# End-to-end tests of the `lvt` tool on the virtual lab (DDS domain ids 80-89 if any need DDS).
lvt_add_test(NAME integration/demo_static
  SOURCES demo_static_test.cpp
  LIBS nlohmann_json::nlohmann_json
  TIMEOUT 600)
# The test runs build/bin/lvt, so it must exist and be current.
add_dependencies(test_integration_demo_static lvt)

# The live system (issue 6): every service a process, started with `lvt up` (domains 100-103,
# metrics ports 19100-19499). Each case calibrates the virtual lab first.
lvt_add_test(NAME integration/live
  SOURCES live_test.cpp
  LIBS lvt::runtime nlohmann_json::nlohmann_json
  TIMEOUT 900)
target_include_directories(test_integration_live PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_integration_live lvt lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker)
# Real-time runs of seven processes: alone, so that `ctest -j2` on a 2-core machine does not
# starve them of CPU while they are judged.
set_tests_properties(integration/live PROPERTIES RUN_SERIAL TRUE)
add_dependencies(test_integration_live lvt-recorder)
# The walk's recording decoded by Foxglove's libraries (tests/recorder/CMakeLists.txt installs
# them; LVT_NODE is found there).
if(LVT_NODE)
  set_tests_properties(integration/live PROPERTIES FIXTURES_REQUIRED foxglove)
  set_property(TEST integration/live APPEND PROPERTY ENVIRONMENT
    "LVT_FOXGLOVE_DECODER=${CMAKE_BINARY_DIR}/foxglove/decode_mcap.mjs;LVT_NODE=${LVT_NODE}")
endif()

# Restarts and stops seen downstream (issue 11): each service SIGKILLed under `lvt up` and
# read again, a gateway SIGSTOPped, the demo with a tracker restart (domains 104-106, metrics
# ports 19500-19599). Real time as well: alone.
lvt_add_test(NAME integration/restart
  SOURCES restart_test.cpp
  LIBS lvt::runtime nlohmann_json::nlohmann_json
  TIMEOUT 1200)
target_include_directories(test_integration_restart PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_integration_restart lvt lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker)
set_tests_properties(integration/restart PROPERTIES RUN_SERIAL TRUE)

# Mutants of valid inputs through the real `lvt` (issue 11): each refused naming its file and
# line, or harmless; no crash, hang or nonsense accepted. About 580 short runs, two at a time
# (~15 s on two cores).
lvt_add_test(NAME integration/mutation
  SOURCES mutation_test.cpp
  LIBS lvt::runtime nlohmann_json::nlohmann_json
  TIMEOUT 300)
target_include_directories(test_integration_mutation PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_integration_mutation lvt)

# Every numeric option of every lvt subcommand refused outside its documented range (issue 11).
add_test(NAME integration/cli_options
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_options_test.sh $<TARGET_FILE:lvt>)
set_tests_properties(integration/cli_options PROPERTIES TIMEOUT 120 LABELS integration)

# Replays of the committed recording tests/data/replay-walk (issue 13): lvt track against the
# golden output, and lvt replay into a live lvt-tracker against lvt track (domain 107).
lvt_add_test(NAME integration/replay
  SOURCES replay_test.cpp
  LIBS lvt::recording lvt::runtime
  TIMEOUT 300 REAL_TIME)
target_include_directories(test_integration_replay PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
add_dependencies(test_integration_replay lvt lvt-tracker)
# Alone: beside two CPU-bound tests the live tracker fed by `lvt replay` differed from lvt track
# on 68 instants by up to 0.4 mm (seen at 032e0a7 and after; 1 run in 6), most likely mirror
# states delivered after the tracker's 100 ms data-time wait, so that it extrapolated angles
# lvt track interpolates. Markers3D does not say which instants used extrapolated rays, so the
# test cannot leave them out yet (noted for planning).
set_tests_properties(integration/replay PROPERTIES RUN_SERIAL TRUE)
