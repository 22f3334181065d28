# One library per folder, in layer order: a folder may link only the ones listed before it.
foreach(layer geometry photogrammetry calibration config sim io dds wire runtime)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
