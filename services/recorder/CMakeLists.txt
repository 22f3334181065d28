# lvt-recorder (issue 13, docs/recording.md). recorder_core: the [services.recorder] reader and
# the disk side (queue, MCAP writing, rotation), without DDS, for tests, `lvt check-config` and
# the benchmark. recorder_service adds the DDS readers. main.cpp runs it under lvt::runtime.
add_library(recorder_core STATIC recorder_options.cpp recording_sink.cpp)
target_include_directories(recorder_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(recorder_core PUBLIC lvt::mcap lvt::config lvt::recording Threads::Threads)
lvt_set_warnings(recorder_core)

add_library(recorder_service STATIC recorder.cpp)
target_include_directories(recorder_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(recorder_service
  PUBLIC recorder_core lvt::recording lvt::dds lvt::runtime
  PRIVATE nlohmann_json::nlohmann_json)
lvt_set_warnings(recorder_service)

add_executable(lvt-recorder main.cpp)
target_link_libraries(lvt-recorder PRIVATE recorder_service lvt::runtime CLI11::CLI11)
lvt_set_warnings(lvt-recorder)
