lvt_add_test(NAME recording/idl_texts SOURCES idl_texts_test.cpp LIBS lvt::recording TIMEOUT 60)

# recording::ReadMotion on a take written in the test, then the real `lvt export` on it, on a
# cut-off copy, a foreign file and a missing one.
lvt_add_test(NAME recording/export SOURCES motion_from_recording_test.cpp
  LIBS lvt::recording lvt::io lvt::runtime nlohmann_json::nlohmann_json TIMEOUT 120)
add_dependencies(test_recording_export lvt)
target_include_directories(test_recording_export PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
