# lvt-tracker (issue 6): tracker_core is the DDS-free computation (tested in tests/tracker and
# used in-process by the live demo); tracker_service adds the wire; main.cpp only runs it.
add_library(tracker_core STATIC tracker_core.cpp tracker_solve.cpp)
add_library(lvt::tracker_core ALIAS tracker_core)
target_include_directories(tracker_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tracker_core PUBLIC lvt::calibration lvt::photogrammetry lvt::geometry)
lvt_set_warnings(tracker_core)

# tracker_options: the [services.tracker] reader, without DDS (the service, `lvt` and its
# check-config use it).
add_library(tracker_options STATIC tracker_options.cpp)
target_include_directories(tracker_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tracker_options PUBLIC tracker_core lvt::config lvt::wire)
lvt_set_warnings(tracker_options)

# tracker_wire: CameraFrame -> FrameInput and Solution -> Markers3D / RigidBodyPose, the one copy
# of the tracker's sample conversions (the service, the live demo and the latency benchmark
# link it); the generated types only, no DDS entity.
add_library(tracker_wire STATIC tracker_wire.cpp)
target_include_directories(tracker_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tracker_wire PUBLIC tracker_core lvt::dds lvt::geometry)
lvt_set_warnings(tracker_wire)

add_library(tracker_service STATIC tracker_service.cpp)
target_include_directories(tracker_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tracker_service
  PUBLIC tracker_core tracker_options tracker_wire lvt::wire lvt::dds lvt::runtime)
lvt_set_warnings(tracker_service)

# tracker_offline: `lvt track`, the core run on a recording (no DDS entities).
add_library(tracker_offline STATIC offline_tracking.cpp)
target_include_directories(tracker_offline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tracker_offline
  PUBLIC tracker_core tracker_options tracker_wire lvt::wire lvt::recording lvt::config)
lvt_set_warnings(tracker_offline)

add_executable(lvt-tracker main.cpp)
target_link_libraries(lvt-tracker PRIVATE tracker_service)
lvt_set_warnings(lvt-tracker)
