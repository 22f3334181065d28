# build/bin/lvt: the command-line tool. Each subcommand is one cmd_*.cpp that registers
# itself (command_registry.h); list new ones here and link the library they use.
add_executable(lvt
  main.cpp
  cmd_version.cpp
)
target_link_libraries(lvt PRIVATE CLI11::CLI11 Threads::Threads)
target_compile_definitions(lvt PRIVATE LVT_VERSION="${PROJECT_VERSION}")
lvt_set_warnings(lvt)
