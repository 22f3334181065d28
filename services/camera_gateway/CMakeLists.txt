# lvt-camera-gateway: camera-gateway@U (issue 6, docs/camera-gateway.md).
# camera_gateway_core: the frame checks and the internal correction, the driver interface and
# the replay driver (recordings through lvt::recording: generated types and CDR decoding); no
# DDS entity, so its tests need no participant. camera_gateway_dds: the
# virtual-lab driver and the Gateway (DDS, metrics, calibration updates). main.cpp runs it
# under lvt::runtime.
add_library(camera_gateway_core STATIC frame_correction.cpp replay_driver.cpp camera_raw_sample.cpp)
target_include_directories(camera_gateway_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(camera_gateway_core PUBLIC lvt::photogrammetry lvt::io lvt::recording)
lvt_set_warnings(camera_gateway_core)

# camera_gateway_options: the [services.camera_gateway] reader, without DDS (the service and
# `lvt check-config` use it).
add_library(camera_gateway_options STATIC gateway_options.cpp)
target_include_directories(camera_gateway_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(camera_gateway_options PUBLIC camera_gateway_core lvt::config)
lvt_set_warnings(camera_gateway_options)

add_library(camera_gateway_dds STATIC labsim_driver.cpp gateway.cpp)
target_include_directories(camera_gateway_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(camera_gateway_dds
  PUBLIC camera_gateway_core camera_gateway_options lvt::wire lvt::dds lvt::runtime)
lvt_set_warnings(camera_gateway_dds)

add_executable(lvt-camera-gateway main.cpp)
target_link_libraries(lvt-camera-gateway PRIVATE camera_gateway_dds lvt::runtime CLI11::CLI11)
lvt_set_warnings(lvt-camera-gateway)
