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
