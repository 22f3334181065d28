# One folder of tests per layer; ctest names them layer/name.
# Services' own tests are in folders named after the service.
foreach(layer architecture geometry photogrammetry calibration config sim io mcap evaluation dds wire runtime recording recorder
              camera_gateway mirror_controller tracker calibrator services deploy integration bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
