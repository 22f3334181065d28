# lvt::config: the lab config file, read once and checked: the one TOML reader
# (toml_reader.h: types, ranges, key paths, lines, unknown keys refused) and the lab config
# model every service, the launcher and the virtual lab read (lab_config.h), and how every
# number of the project is read from and written to text (number_text.h). No DDS.
lvt_add_library(NAME config
  SOURCES
    number_text.cpp
    toml_reader.cpp
    nearest_word.cpp
    lab_config.cpp
  PUBLIC_LIBS
    Eigen3::Eigen
    tomlplusplus::tomlplusplus
  PRIVATE_LIBS
    lvt::photogrammetry)
