lvt_add_test(NAME photogrammetry/camera_model SOURCES camera_model_test.cpp LIBS lvt::photogrammetry TIMEOUT 60)
lvt_add_test(NAME photogrammetry/lut_correction SOURCES lut_correction_test.cpp LIBS lvt::photogrammetry TIMEOUT 60)
lvt_add_test(NAME photogrammetry/triangulation SOURCES triangulation_test.cpp LIBS lvt::photogrammetry TIMEOUT 120)
lvt_add_test(NAME photogrammetry/noise_gate SOURCES noise_gate_test.cpp LIBS lvt::photogrammetry TIMEOUT 120)
lvt_add_test(NAME photogrammetry/opencv_lens SOURCES opencv_lens_test.cpp LIBS lvt::photogrammetry TIMEOUT 60)
lvt_add_test(NAME photogrammetry/intensity_correction SOURCES intensity_correction_test.cpp LIBS lvt::photogrammetry TIMEOUT 60)
# OpenCV (optional, as for the benchmarks) is the independent reference for its own model.
if(OpenCV_FOUND)
  target_compile_definitions(test_photogrammetry_opencv_lens PRIVATE LVT_HAVE_OPENCV=1)
  target_include_directories(test_photogrammetry_opencv_lens SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(test_photogrammetry_opencv_lens PRIVATE ${OpenCV_LIBS})
endif()
lvt_add_test(NAME photogrammetry/rigid_body SOURCES rigid_body_test.cpp LIBS lvt::photogrammetry TIMEOUT 120)
lvt_add_test(NAME photogrammetry/robust_rigid_body SOURCES robust_rigid_body_test.cpp LIBS lvt::photogrammetry TIMEOUT 120)
lvt_add_test(NAME photogrammetry/reflections SOURCES reflections_test.cpp LIBS lvt::photogrammetry TIMEOUT 60)
lvt_add_test(NAME photogrammetry/direct_pose SOURCES direct_pose_test.cpp LIBS lvt::photogrammetry TIMEOUT 300)

# Benchmarks: build/bin/bench_photogrammetry. OpenCV (benchmark-only, optional) runs the same
# work beside ours when the top-level find_package(OpenCV) found it.
lvt_add_benchmark(NAME photogrammetry SOURCES photogrammetry_bench.cpp LIBS lvt::photogrammetry)
if(TARGET bench_photogrammetry AND OpenCV_FOUND)
  target_compile_definitions(bench_photogrammetry PRIVATE LVT_HAVE_OPENCV=1)
  target_include_directories(bench_photogrammetry SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(bench_photogrammetry PRIVATE ${OpenCV_LIBS})
endif()

# `lvt triangulate` end to end, when the lvt tool is part of this build.
if(TARGET lvt)
  add_test(NAME photogrammetry/cli_triangulate
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_triangulate_test.sh $<TARGET_FILE:lvt>
            ${CMAKE_CURRENT_SOURCE_DIR}/data/cli-triangulate)
  set_tests_properties(photogrammetry/cli_triangulate PROPERTIES TIMEOUT 60 LABELS photogrammetry)
  # Weights and the noise gate on a four-camera OpenCV case the test makes (issue 18).
  lvt_add_test(NAME photogrammetry/cli_noise_gate SOURCES cli_noise_gate_test.cpp
    LIBS lvt::photogrammetry lvt::runtime nlohmann_json::nlohmann_json TIMEOUT 120)
  target_include_directories(test_photogrammetry_cli_noise_gate PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
  add_dependencies(test_photogrammetry_cli_noise_gate lvt)
endif()
