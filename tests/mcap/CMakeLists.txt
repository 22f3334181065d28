lvt_add_test(NAME mcap/container
  SOURCES container_test.cpp spec_bytes_test.cpp recovery_test.cpp
  LIBS lvt::mcap TIMEOUT 120)
# The seeds of the fuzzer (tests/fuzz/mcap_reader_fuzz.cpp), read by a unit test.
target_compile_definitions(test_mcap_container PRIVATE
  LVT_MCAP_CORPUS_DIR="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/mcap_reader")
