# lvt::recording — what the project's recordings contain beyond the MCAP container: the
# topic contract's IDL embedded as self-contained schema texts, the channel and metadata
# conventions, and typed access to recorded samples (docs/recording.md). The recorder writes
# with it; replay, offline tracking and exports read with it.
set(LVT_IDL_TEXTS_CPP ${CMAKE_CURRENT_BINARY_DIR}/idl_texts_generated.cpp)
set(LVT_IDL_ABSOLUTE ${LVT_IDL_NAMES})
list(TRANSFORM LVT_IDL_ABSOLUTE PREPEND ${LVT_IDL_DIR}/)
add_custom_command(OUTPUT ${LVT_IDL_TEXTS_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${LVT_IDL_TEXTS_CPP} -DIDL_DIR=${LVT_IDL_DIR}
          "-DFILES=${LVT_IDL_NAMES}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedIdl.cmake
  DEPENDS ${LVT_IDL_ABSOLUTE} ${PROJECT_SOURCE_DIR}/cmake/EmbedIdl.cmake
  COMMENT "Embedding the self-contained IDL of every topic"
  VERBATIM)

lvt_add_library(NAME recording
  SOURCES idl_texts.cpp recording_file.cpp recording_writer.cpp motion_from_recording.cpp ${LVT_IDL_TEXTS_CPP}
  PUBLIC_LIBS lvt::mcap lvt::dds lvt::idl lvt::io lvt::config)
