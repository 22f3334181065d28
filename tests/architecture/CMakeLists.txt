# The layer table (cmake/LvtLayers.cmake) enforced: every #include of common/ respects it, and
# the two checks do fail on a fixture that breaks it (an upward include; an upward link).
set(check ${PROJECT_SOURCE_DIR}/cmake/CheckLayerIncludes.cmake)
set(fixtures ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)

add_test(NAME architecture/layers COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${check})

add_test(NAME architecture/upward_include_fails
         COMMAND ${CMAKE_COMMAND} -DROOT=${fixtures}/upward_include -P ${check})
set_tests_properties(architecture/upward_include_fails PROPERTIES
  PASS_REGULAR_EXPRESSION "common/geometry/rotation.h:6: common/geometry \\(layer 0\\) includes dds/")

add_test(NAME architecture/upward_link_fails
         COMMAND ${CMAKE_COMMAND} -S ${fixtures}/upward_link
                 -B ${CMAKE_CURRENT_BINARY_DIR}/upward_link -G ${CMAKE_GENERATOR}
                 -DLVT_SOURCE_DIR=${PROJECT_SOURCE_DIR})
set_tests_properties(architecture/upward_link_fails PROPERTIES
  PASS_REGULAR_EXPRESSION "lvt::geometry \\(layer 0\\) links lvt::dds \\(layer [0-9]+\\)")

set_tests_properties(architecture/layers architecture/upward_include_fails
                     architecture/upward_link_fails PROPERTIES TIMEOUT 60 LABELS architecture)
