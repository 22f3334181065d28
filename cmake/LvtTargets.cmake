# Target helpers of the project, shared with the layer-check fixture (tests/architecture).
include(${CMAKE_CURRENT_LIST_DIR}/LvtLayers.cmake)

# One place for the warning set. Every project target calls this.
function(lvt_set_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow>
    $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra>)
  if(LVT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# lvt_add_library(NAME geometry SOURCES a.cpp b.cpp PUBLIC_LIBS lvt::x PRIVATE_LIBS y)
# makes target lvt_<NAME> with alias lvt::<NAME>; its headers are included as
# "<NAME>/header.h" (the include root is common/). NAME must be in the layer table
# (cmake/LvtLayers.cmake), and linking a project library that is not on a lower layer fails
# here, at configure time.
function(lvt_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  lvt_check_layer_links(${ARG_NAME} ${ARG_PUBLIC_LIBS} ${ARG_PRIVATE_LIBS})
  add_library(lvt_${ARG_NAME} STATIC ${ARG_SOURCES})
  add_library(lvt::${ARG_NAME} ALIAS lvt_${ARG_NAME})
  target_include_directories(lvt_${ARG_NAME} PUBLIC ${PROJECT_SOURCE_DIR}/common)
  target_link_libraries(lvt_${ARG_NAME} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  lvt_set_warnings(lvt_${ARG_NAME})
endfunction()
