# build/bin/lvt: the command-line tool. Each subcommand is one cmd_*.cpp that registers
# itself (command_registry.h); list new ones here and link the library they use.
add_executable(lvt
  main.cpp
  cmd_calib.cpp
  cmd_version.cpp
  cmd_sim.cpp
  cmd_status.cpp
  cmd_up.cpp
  cmd_triangulate.cpp
  number_option.cpp
  cmd_demo.cpp
  demo_live.cpp
)
target_link_libraries(lvt PRIVATE CLI11::CLI11 Threads::Threads)
target_link_libraries(lvt PRIVATE lvt::runtime)  # cmd_up
target_link_libraries(lvt PRIVATE lvt::dds lvt::config)  # cmd_status
target_link_libraries(lvt PRIVATE lvt::photogrammetry nlohmann_json::nlohmann_json)  # cmd_triangulate
target_link_libraries(lvt PRIVATE lvt::calibration lvt::io nlohmann_json::nlohmann_json)  # cmd_calib
target_link_libraries(lvt PRIVATE lvt::sim lvt::io)  # cmd_sim
target_link_libraries(lvt PRIVATE lvt::sim lvt::calibration lvt::photogrammetry lvt::runtime tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)  # cmd_demo
target_link_libraries(lvt PRIVATE tracker_service lvt::dds)  # demo_live: the true-calibration tracker
target_compile_definitions(lvt PRIVATE LVT_VERSION="${PROJECT_VERSION}")
lvt_set_warnings(lvt)
