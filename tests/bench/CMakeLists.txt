# Benchmarks across processes (not ctest tests): they print figures, they assert nothing about
# speed. DDS domains 120-124. docs/benchmarks.md lists them and the measured tables.
if(TARGET tracker_core AND TARGET lvt-tracker AND LVT_BUILD_BENCHMARKS)
  # The live-tracker harness both end-to-end benchmarks play (live_harness.h).
  add_library(bench_live_harness STATIC live_harness.cpp)
  # synthetic.h: the tracker tests' known geometry (read-only here).
  target_include_directories(bench_live_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/tests/tracker)
  target_link_libraries(bench_live_harness PUBLIC tracker_core lvt::runtime lvt::io lvt::dds)
  lvt_set_warnings(bench_live_harness)
  foreach(bench live_latency live_scale)
    lvt_add_benchmark(NAME ${bench} SOURCES bench_${bench}.cpp LIBS bench_live_harness)
    if(TARGET bench_${bench})
      add_dependencies(bench_${bench} lvt-tracker)
    endif()
  endforeach()
endif()
# The live lab's CPU and memory per service and per unit, plain and secure (issues 16, 17).
if(TARGET lvt AND TARGET lvt-tracker)
  lvt_add_benchmark(NAME live_cpu SOURCES bench_live_cpu.cpp
    LIBS lvt::runtime lvt::config nlohmann_json::nlohmann_json)
  if(TARGET bench_live_cpu)
    target_compile_definitions(bench_live_cpu PRIVATE LVT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(bench_live_cpu lvt lvt-labsim lvt-camera-gateway lvt-mirror-controller
                     lvt-tracker lvt-recorder)
  endif()
endif()
