# lvt-mirror-controller (issue 6): mirror_controller_core is the DDS-free controller (mode
# machine and the tracking law of thesis 6.1.4), mirror_controller_service wires it to DDS and
# the runtime; main.cpp only runs it. docs/mirror-controller.md.
add_library(mirror_controller_core STATIC controller.cpp controller_pointing.cpp state_cadence.cpp)
target_include_directories(mirror_controller_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mirror_controller_core PUBLIC lvt::calibration Eigen3::Eigen)
lvt_set_warnings(mirror_controller_core)

# mirror_controller_options: the [services.mirror_controller] reader, without DDS (the service
# and `lvt check-config` use it).
add_library(mirror_controller_options STATIC mirror_controller_options.cpp)
target_include_directories(mirror_controller_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mirror_controller_options PUBLIC mirror_controller_core lvt::config)
lvt_set_warnings(mirror_controller_options)

add_library(mirror_controller_service STATIC mirror_controller_service.cpp)
target_include_directories(mirror_controller_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mirror_controller_service
  PUBLIC mirror_controller_core mirror_controller_options lvt::wire lvt::dds lvt::runtime
    prometheus-cpp::pull)
lvt_set_warnings(mirror_controller_service)

add_executable(lvt-mirror-controller main.cpp)
target_link_libraries(lvt-mirror-controller PRIVATE mirror_controller_service CLI11::CLI11)
lvt_set_warnings(lvt-mirror-controller)

