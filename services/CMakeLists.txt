# One folder per process; services/lvt is the command-line tool that dispatches subcommands.
foreach(service labsim camera_gateway mirror_controller tracker calibrator recorder lvt)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${service}/CMakeLists.txt)
    add_subdirectory(${service})
  endif()
endforeach()

# Every program `lvt demo` runs, and nothing else: `./lvt demo` builds this target only.
add_custom_target(lvt-programs)
foreach(program lvt lvt-labsim lvt-camera-gateway lvt-mirror-controller lvt-tracker
                lvt-calibrator lvt-recorder)
  if(TARGET ${program})
    add_dependencies(lvt-programs ${program})
  endif()
endforeach()
