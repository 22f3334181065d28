# libFuzzer targets for the readers of untrusted input (tests/fuzz/README.md). Built only with
# -DLVT_FUZZ=ON and clang; the libraries they link must be instrumented too, so configure the
# whole tree with -fsanitize=fuzzer-no-link,address,undefined in CMAKE_C_FLAGS/CMAKE_CXX_FLAGS
# (README.md has the line). Executables land in build-fuzz/fuzz/; tests/fuzz/run.sh runs them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "LVT_FUZZ needs clang (libFuzzer): configure with CC=clang-14 CXX=clang++-14")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(WARNING "LVT_FUZZ: CMAKE_CXX_FLAGS lacks -fsanitize=fuzzer-no-link,address,undefined; "
                  "the libraries will not be instrumented (no coverage feedback inside them)")
endif()

set(LVT_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)

# lvt_add_fuzzer(NAME mcap_reader SOURCES x.cpp LIBS ...) -> build-fuzz/fuzz/fuzz_<NAME>.
function(lvt_add_fuzzer)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(fuzz_${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(fuzz_${ARG_NAME} PRIVATE ${ARG_LIBS})
  target_compile_options(fuzz_${ARG_NAME} PRIVATE ${LVT_FUZZ_FLAGS})
  target_link_options(fuzz_${ARG_NAME} PRIVATE ${LVT_FUZZ_FLAGS})
  set_target_properties(fuzz_${ARG_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  lvt_set_warnings(fuzz_${ARG_NAME})
  add_dependencies(fuzz fuzz_${ARG_NAME})
endfunction()

add_custom_target(fuzz)

# 1. MCAP container + recordings: lvt::mcap::Reader, lvt::recording::RecordingFile and
#    lvt::dds::DecodeCdr of every message of a usable channel.
lvt_add_fuzzer(NAME mcap_reader SOURCES mcap_reader_fuzz.cpp LIBS lvt::mcap lvt::recording lvt::dds)
# 2. calibration-data file (CSV sections): lvt::io::ParseCalibrationData.
lvt_add_fuzzer(NAME calibration_data SOURCES calibration_data_fuzz.cpp LIBS lvt::io)
# 3. unit calibration files (JSON): ParseInternalCalibration and ParseLvtUnitCalibration.
lvt_add_fuzzer(NAME unit_calibration SOURCES unit_calibration_fuzz.cpp LIBS lvt::io)
# 4. lab config (TOML): lvt::config::ParseLabConfig, then every service's Check*Config reader.
lvt_add_fuzzer(NAME lab_config SOURCES lab_config_fuzz.cpp
  LIBS lvt::config tracker_options labsim_options camera_gateway_options mirror_controller_options
       recorder_core)
target_compile_definitions(fuzz_lab_config PRIVATE LVT_FUZZ_LAB_FOLDER="${PROJECT_SOURCE_DIR}/deploy/labs")

# Writes the seed inputs of tests/fuzz/corpus/ (valid files made by the project's own writers):
#   build-fuzz/fuzz/fuzz_make_seeds tests/fuzz/corpus
# Not a fuzzer: built without -fsanitize=fuzzer (it has its own main).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE lvt::mcap lvt::recording lvt::dds lvt::io lvt::config
  nlohmann_json::nlohmann_json)
target_compile_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
target_link_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
set_target_properties(fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
lvt_set_warnings(fuzz_make_seeds)
