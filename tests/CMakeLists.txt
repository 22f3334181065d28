# One folder of tests per layer; ctest names them layer/name.
foreach(layer geometry photogrammetry calibration sim io dds runtime services integration bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
