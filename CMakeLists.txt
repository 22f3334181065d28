cmake_minimum_required(VERSION 3.25)
# C is needed: idlc emits C99 for the topic types.
project(lvt VERSION 0.1.0 DESCRIPTION "Large Volume TRACK on DDS" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(LVT_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
set(LVT_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined or thread")
option(LVT_BUILD_TESTS "Build the tests (needs GoogleTest)" ON)
option(LVT_BUILD_BENCHMARKS "Build the Google Benchmark programs (with the tests)" ON)
option(LVT_FUZZ "build libFuzzer targets (needs clang; tests/fuzz/README.md)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

if(LVT_SANITIZE)
  add_compile_options(-fsanitize=${LVT_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${LVT_SANITIZE})
endif()

# ---- Dependencies: all from Debian packages (deploy/debian-packages.txt) ----
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(CycloneDDS 0.10 REQUIRED)
find_package(spdlog REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# Chunk compression of recordings (MCAP zstd and lz4).
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
if(LVT_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(LVT_BUILD_TESTS AND LVT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  # OpenCV is optional and used only by benchmarks, to print our figures beside its own.
  find_package(OpenCV QUIET COMPONENTS core calib3d)
endif()

# ---- Project-wide helpers ----

include(cmake/LvtTargets.cmake)  # lvt_set_warnings, lvt_add_library (with the layer check)

# lvt_add_test(NAME layer/name SOURCES t.cpp LIBS lvt::x [TIMEOUT s] [LABELS l] [NO_GTEST_MAIN]
#              [REAL_TIME])
# adds one test executable and registers it in ctest as "layer/name", so
# `ctest -R geometry/` runs one layer. Every test is bounded in time. REAL_TIME marks a test
# that runs service processes in real time and judges their timing (watchdog pings, data
# rates, staleness): such tests hold the ctest resource lock "real_time", so `ctest -j2` never
# runs two of them at once on a 2-core machine, while other tests still run beside them.
function(lvt_add_test)
  cmake_parse_arguments(ARG "NO_GTEST_MAIN;REAL_TIME" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS;ARGS" ${ARGN})
  string(REPLACE "/" "_" exe "test_${ARG_NAME}")
  add_executable(${exe} ${ARG_SOURCES})
  if(ARG_NO_GTEST_MAIN)
    target_link_libraries(${exe} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock)
  else()
    target_link_libraries(${exe} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main)
  endif()
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  lvt_set_warnings(${exe})
  add_test(NAME ${ARG_NAME} COMMAND ${exe} ${ARG_ARGS})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  string(REGEX REPLACE "/.*" "" layer "${ARG_NAME}")
  set_tests_properties(${ARG_NAME} PROPERTIES
    TIMEOUT ${ARG_TIMEOUT}
    LABELS "${layer};${ARG_LABELS}"
    ENVIRONMENT "LVT_SOURCE_DIR=${PROJECT_SOURCE_DIR};LVT_BINARY_DIR=${CMAKE_BINARY_DIR};CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds/loopback.xml")
  if(ARG_REAL_TIME)
    set_tests_properties(${ARG_NAME} PROPERTIES RESOURCE_LOCK real_time)
  endif()
endfunction()

# lvt_add_benchmark(NAME name SOURCES b.cpp LIBS ...) -> build/bin/bench_<name>.
function(lvt_add_benchmark)
  if(NOT LVT_BUILD_BENCHMARKS OR NOT LVT_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(bench_${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(bench_${ARG_NAME} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  lvt_set_warnings(bench_${ARG_NAME})
endfunction()

enable_testing()

# Layer order (docs/architecture.md): geometry -> photogrammetry -> calibration -> sim, io;
# dds and runtime beside them; services on top. Each folder links only downwards.
add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(services)
if(LVT_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(LVT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# clang-format over the project's own sources; CI-style check with `cmake --build build -t format-check`.
find_program(CLANG_FORMAT_PROGRAM clang-format)
if(CLANG_FORMAT_PROGRAM)
  file(GLOB_RECURSE LVT_FORMAT_SOURCES CONFIGURE_DEPENDS
    ${PROJECT_SOURCE_DIR}/common/*.h ${PROJECT_SOURCE_DIR}/common/*.cpp
    ${PROJECT_SOURCE_DIR}/services/*.h ${PROJECT_SOURCE_DIR}/services/*.cpp
    ${PROJECT_SOURCE_DIR}/tests/*.h ${PROJECT_SOURCE_DIR}/tests/*.cpp)
  add_custom_target(format
    COMMAND ${CLANG_FORMAT_PROGRAM} -i ${LVT_FORMAT_SOURCES}
    COMMENT "clang-format -i over the sources")
  add_custom_target(format-check
    COMMAND ${CLANG_FORMAT_PROGRAM} --dry-run --Werror ${LVT_FORMAT_SOURCES}
    COMMENT "clang-format check")
endif()
