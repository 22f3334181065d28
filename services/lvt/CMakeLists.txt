# build/bin/lvt: the command-line tool. Each subcommand is one cmd_*.cpp that registers
# itself (command_registry.h); list new ones here and link the library they use. `lvt calib`
# is two (cmd_calib_lvt.cpp: `lvt calib lvt`), `lvt demo` the folder demo/.
add_executable(lvt
  main.cpp
  cmd_calib.cpp
  cmd_calib_lvt.cpp
  cmd_check_config.cpp
  cmd_version.cpp
  cmd_sim.cpp
  cmd_status.cpp
  cmd_up.cpp
  cmd_triangulate.cpp
  cmd_record.cpp
  cmd_track.cpp
  cmd_replay.cpp
  cmd_export.cpp
  cmd_install.cpp
  cmd_prometheus_config.cpp
  cmd_pki.cpp
  cmd_publish_calibration.cpp
  cmd_calibrate.cpp
  lab_participant.cpp
  lab_session.cpp
  true_tracker.cpp
  calibration_datum.cpp
  # `lvt verify` (docs/calibrator.md, "Verification")
  verify/cmd_verify.cpp
  verify/verify_monitor.cpp
  verify/verify_report.cpp
  # `lvt demo` (docs/demo.md, "Code")
  demo/cmd_demo.cpp
  demo/calibration_commands.cpp
  demo/run_config.cpp
  demo/live_demo.cpp
  demo/live_monitor.cpp
  demo/scoring.cpp
  demo/static_calibration.cpp
  demo/static_map.cpp
  demo/report.cpp
)
target_include_directories(lvt PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lvt PRIVATE CLI11::CLI11 Threads::Threads)
target_link_libraries(lvt PRIVATE lvt::runtime)  # cmd_up
target_link_libraries(lvt PRIVATE lvt::runtime labsim_options tracker_options camera_gateway_options
                                  mirror_controller_options recorder_core)  # cmd_check_config
target_link_libraries(lvt PRIVATE lvt::dds lvt::config)  # cmd_status, cmd_pki
target_link_libraries(lvt PRIVATE lvt::wire)  # cmd_publish_calibration
target_link_libraries(lvt PRIVATE calibrator_plan tomlplusplus::tomlplusplus)  # cmd_calibrate, cmd_check_config
target_link_libraries(lvt PRIVATE lvt::recording lvt::mcap)  # cmd_record
target_link_libraries(lvt PRIVATE tracker_offline)  # cmd_track
target_link_libraries(lvt PRIVATE lvt::recording lvt::io nlohmann_json::nlohmann_json)  # cmd_export
target_link_libraries(lvt PRIVATE lvt::photogrammetry nlohmann_json::nlohmann_json)  # cmd_triangulate
target_link_libraries(lvt PRIVATE lvt::calibration lvt::io nlohmann_json::nlohmann_json)  # cmd_calib
target_link_libraries(lvt PRIVATE lvt::sim lvt::io)  # cmd_sim
target_link_libraries(lvt PRIVATE lvt::sim lvt::evaluation lvt::calibration lvt::photogrammetry lvt::runtime lvt::io tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)  # demo
# demo/live_monitor: the true-calibration tracker in process, with the tracker's options and
# sample conversions; not the tracker service (lvt runs lvt-tracker as a process).
target_link_libraries(lvt PRIVATE tracker_core tracker_options tracker_wire lvt::dds)
target_compile_definitions(lvt PRIVATE LVT_VERSION="${PROJECT_VERSION}")
# cmd_install copies deploy/ and docs/ from the tree this build was configured from, and
# cmd_prometheus_config the alert rules; only those files see the path, so ccache keeps the
# others of a clone elsewhere.
set_source_files_properties(cmd_install.cpp cmd_prometheus_config.cpp PROPERTIES
  COMPILE_DEFINITIONS "LVT_SOURCE_TREE=\"${PROJECT_SOURCE_DIR}\"")
lvt_set_warnings(lvt)
