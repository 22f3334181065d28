# lvt-labsim: the virtual lab on DDS (issue 4). The logic is the labsim_core library (tested
# in tests/sim/labsim_test.cpp); main.cpp only runs it under lvt::runtime. labsim_options reads
# its configuration without DDS, for the service and for `lvt check-config`.
add_library(labsim_options STATIC labsim_options.cpp)
target_include_directories(labsim_options PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(labsim_options PUBLIC lvt::sim lvt::config)
lvt_set_warnings(labsim_options)

add_library(labsim_core STATIC labsim.cpp)
target_include_directories(labsim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(labsim_core PUBLIC lvt::sim lvt::dds lvt::geometry)
lvt_set_warnings(labsim_core)

add_executable(lvt-labsim main.cpp)
target_link_libraries(lvt-labsim PRIVATE labsim_core labsim_options lvt::runtime CLI11::CLI11)
lvt_set_warnings(lvt-labsim)
