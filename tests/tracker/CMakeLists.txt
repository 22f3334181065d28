# Tracker tests (issue 6). DDS tests use domains 90-99.
if(TARGET tracker_core)
  lvt_add_test(NAME tracker/core SOURCES core_test.cpp LIBS tracker_core TIMEOUT 120)
  lvt_add_test(NAME tracker/virtual_lab SOURCES virtual_lab_test.cpp
    LIBS tracker_core lvt::sim lvt::runtime lvt::evaluation TIMEOUT 300)
  lvt_add_test(NAME tracker/reflection_model SOURCES reflection_model_test.cpp
    LIBS tracker_options lvt::sim lvt::evaluation TIMEOUT 120)
  lvt_add_benchmark(NAME tracker SOURCES bench_tracker.cpp LIBS tracker_core)
  if(TARGET bench_tracker)
    target_include_directories(bench_tracker PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  endif()
endif()
if(TARGET tracker_wire)
  lvt_add_test(NAME tracker/wire SOURCES wire_test.cpp LIBS tracker_wire TIMEOUT 60)
endif()
if(TARGET lvt-tracker)
  lvt_add_test(NAME tracker/service SOURCES service_test.cpp
    LIBS tracker_core lvt::wire lvt::runtime lvt::io TIMEOUT 120 REAL_TIME)
  add_dependencies(test_tracker_service lvt-tracker)
endif()
