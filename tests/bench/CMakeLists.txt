# Benchmarks across processes (not ctest tests): they print figures, they assert nothing about
# speed. DDS domains 120-124. docs/benchmarks.md lists them and the measured tables.
if(TARGET tracker_core AND TARGET lvt-tracker)
  lvt_add_benchmark(NAME live_latency SOURCES bench_live_latency.cpp
    LIBS tracker_core lvt::runtime lvt::io)
  if(TARGET bench_live_latency)
    # synthetic.h: the tracker tests' known geometry (read-only here).
    target_include_directories(bench_live_latency PRIVATE ${PROJECT_SOURCE_DIR}/tests/tracker)
    add_dependencies(bench_live_latency lvt-tracker)
  endif()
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
