# One library per folder, added in the order of the layer table (cmake/LvtLayers.cmake):
# lvt_add_library refuses a link to a library that is not on a lower layer.
foreach(level IN LISTS LVT_LAYERS)
  string(REPLACE "|" ";" peers "${level}")
  foreach(layer IN LISTS peers)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
      add_subdirectory(${layer})
    endif()
  endforeach()
endforeach()
