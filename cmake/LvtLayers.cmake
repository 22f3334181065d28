# The layer table of common/ (docs/architecture.md), lowest first. Libraries on one level are
# peers separated by "|": they may not use each other. A library may link and include only
# libraries on lower levels; "idl" is the generated topic types (headers "lvt/<topic>.h").
# lvt_add_library checks links at configure time; cmake/CheckLayerIncludes.cmake checks every
# #include of common/ against the same table (test architecture/layers). evaluation judges
# results against the virtual lab's truth (lvt demo and the accuracy tests). mcap is the
# recording container (the public MCAP specification): bytes and records only, no DDS.
set(LVT_LAYERS
  geometry
  photogrammetry
  calibration
  config
  "sim|io|mcap"
  "evaluation|idl"
  dds
  "wire|runtime"
  recording)

# Includes a library may not use although their layer is lower, with the reason:
#   sim: the virtual lab computes images physically and must not reuse the tracker's models,
#        or testing the tracker against it would be circular.
set(LVT_LAYER_FORBIDDEN_INCLUDES
  "sim:photogrammetry"
  "sim:calibration")
# System headers the mathematics (geometry, photogrammetry, calibration) may not include:
# no files, consoles, logging or DDS there (results carry their quality instead).
set(LVT_MATH_LAYERS geometry photogrammetry calibration)
set(LVT_MATH_FORBIDDEN_SYSTEM_INCLUDES fstream iostream cstdio spdlog dds)

# lvt_layer_level(NAME OUT): OUT = the level of library NAME in LVT_LAYERS, or -1.
function(lvt_layer_level name out)
  set(level 0)
  foreach(entry IN LISTS LVT_LAYERS)
    string(REPLACE "|" ";" peers "${entry}")
    if(name IN_LIST peers)
      set(${out} ${level} PARENT_SCOPE)
      return()
    endif()
    math(EXPR level "${level} + 1")
  endforeach()
  set(${out} -1 PARENT_SCOPE)
endfunction()

# lvt_check_layer_links(NAME LIBS...): fails the configure step when library NAME links a
# project library (lvt::x) that is not on a lower level.
function(lvt_check_layer_links name)
  lvt_layer_level(${name} own)
  if(own LESS 0)
    message(FATAL_ERROR "lvt_add_library(NAME ${name}): '${name}' is not in the layer table "
                        "LVT_LAYERS (cmake/LvtLayers.cmake); add it at its level")
  endif()
  foreach(lib IN LISTS ARGN)
    if(NOT lib MATCHES "^lvt::(.+)$")
      continue()
    endif()
    set(dep ${CMAKE_MATCH_1})
    lvt_layer_level(${dep} theirs)
    if(theirs LESS 0)
      message(FATAL_ERROR "lvt::${name} links ${lib}, which is not a library of common/ "
                          "(services and tests sit above every layer)")
    elseif(NOT theirs LESS own)
      message(FATAL_ERROR "lvt::${name} (layer ${own}) links ${lib} (layer ${theirs}): a "
                          "library may link only lower layers (cmake/LvtLayers.cmake). Move "
                          "the shared code down, or the dependent code up.")
    endif()
  endforeach()
endfunction()
