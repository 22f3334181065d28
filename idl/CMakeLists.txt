# The topic contract: idl/lvt/*.idl compiled by idlc into ONE static library lvt::idl.
# idlc_generate makes an INTERFACE library whose generated .c would be compiled into every
# consumer (duplicate type descriptors); wrapping it in one STATIC library gives each
# descriptor exactly once (STACK-NOTES). Headers are included as "lvt/<file>.h".
set(LVT_IDL_FILES
  lvt/types.idl
  lvt/camera.idl
  lvt/mirror.idl
  lvt/tracking.idl
  lvt/calibration.idl
  lvt/service.idl
  lvt/rig.idl
  lvt/sim.idl)
# The file names and folder, for the recorder's embedded schemas (common/recording).
set(LVT_IDL_NAMES ${LVT_IDL_FILES} PARENT_SCOPE)
# Real path: idlc's BASE_DIR check compares resolved paths, so a symlinked tree would fail.
file(REAL_PATH ${CMAKE_CURRENT_SOURCE_DIR} LVT_IDL_DIR)
set(LVT_IDL_DIR ${LVT_IDL_DIR} PARENT_SCOPE)
list(TRANSFORM LVT_IDL_FILES PREPEND ${LVT_IDL_DIR}/)

# No WARNINGS override: idlc's no-implicit-extensibility warning stays on, and every type
# states its extensibility.
idlc_generate(TARGET lvt_idl_generated
  FILES ${LVT_IDL_FILES}
  BASE_DIR ${LVT_IDL_DIR}
  INCLUDES ${LVT_IDL_DIR})

get_target_property(LVT_IDL_SOURCES lvt_idl_generated INTERFACE_SOURCES)
add_library(lvt_idl STATIC ${LVT_IDL_SOURCES})
add_library(lvt::idl ALIAS lvt_idl)
add_dependencies(lvt_idl lvt_idl_generated_generate)
target_include_directories(lvt_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
# PUBLIC: consumers must see the same DDS_NDEBUG etc. that ddsc was built with, because
# those definitions change struct layouts in the DDS headers.
target_link_libraries(lvt_idl PUBLIC CycloneDDS::ddsc)
lvt_set_warnings(lvt_idl)
