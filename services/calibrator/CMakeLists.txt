# lvt-calibrator (issue 15, docs/calibrator.md). calibrator_plan: the plan and
# [services.calibrator] readers without DDS (lvt check-config, lvt calibrate, tests);
# calibrator_core adds the DDS side and the run. main.cpp runs it under lvt::runtime.
add_library(calibrator_plan STATIC plan.cpp calibrator_options.cpp observation.cpp)
target_include_directories(calibrator_plan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calibrator_plan PUBLIC lvt::config Eigen3::Eigen PRIVATE tomlplusplus::tomlplusplus)
lvt_set_warnings(calibrator_plan)

add_library(calibrator_core STATIC calibrator.cpp lab_link.cpp result_folder.cpp)
target_include_directories(calibrator_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calibrator_core
  PUBLIC calibrator_plan lvt::dds lvt::runtime lvt::io lvt::wire
  PRIVATE nlohmann_json::nlohmann_json)
lvt_set_warnings(calibrator_core)

add_executable(lvt-calibrator main.cpp)
target_link_libraries(lvt-calibrator PRIVATE calibrator_core lvt::runtime CLI11::CLI11)
lvt_set_warnings(lvt-calibrator)
