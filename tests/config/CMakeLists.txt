# The config layer: the lab config file, its one TOML reader, their errors.
lvt_add_test(NAME config/lab_config SOURCES lab_config_test.cpp LIBS lvt::config TIMEOUT 60)
target_include_directories(test_config_lab_config PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)

# build/bin/bench_config: lab config validation time (issue 11).
lvt_add_benchmark(NAME config SOURCES bench_config.cpp LIBS lvt::config)

# `lvt check-config` run as a process on the shipped labs and on misspelt keys.
lvt_add_test(NAME config/check_config SOURCES check_config_test.cpp LIBS lvt::runtime TIMEOUT 120)
target_include_directories(test_config_check_config PRIVATE ${PROJECT_SOURCE_DIR}/tests/runtime)
