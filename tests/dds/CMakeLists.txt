# DDS layer tests. Domain ids 10-29 (10-13 processes, 14 in-process, 15 lvt status).
# lvt_dds_fixture is the publisher side of the tests between real processes.
add_executable(lvt_dds_fixture fixture.cpp)
target_link_libraries(lvt_dds_fixture PRIVATE lvt::dds)
set_target_properties(lvt_dds_fixture PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
lvt_set_warnings(lvt_dds_fixture)

lvt_add_test(NAME dds/unit SOURCES dds_unit_test.cpp LIBS lvt::dds TIMEOUT 60)

lvt_add_test(NAME dds/processes SOURCES dds_process_test.cpp LIBS lvt::runtime TIMEOUT 120 REAL_TIME)
add_dependencies(test_dds_processes lvt_dds_fixture)

lvt_add_test(NAME dds/lvt_status SOURCES lvt_status_test.cpp LIBS lvt::runtime TIMEOUT 90)
add_dependencies(test_dds_lvt_status lvt_dds_fixture lvt)

# build/bin/bench_dds: per-sample costs of the layer (CDR codec, local write + take).
lvt_add_benchmark(NAME dds SOURCES bench_dds.cpp LIBS lvt::dds)
