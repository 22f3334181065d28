# One folder per process; services/lvt is the command-line tool that dispatches subcommands.
foreach(service labsim camera_gateway mirror_controller tracker calibrator recorder lvt)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${service}/CMakeLists.txt)
    add_subdirectory(${service})
  endif()
endforeach()
