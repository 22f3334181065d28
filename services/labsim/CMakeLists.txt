# lvt-labsim: the virtual lab on DDS (issue 4). The logic is the labsim_core library (tested
# in tests/sim/labsim_test.cpp); main.cpp only runs it under lvt::runtime.
add_library(labsim_core STATIC labsim.cpp)
target_include_directories(labsim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(labsim_core PUBLIC lvt::sim lvt::dds lvt::geometry)
lvt_set_warnings(labsim_core)

add_executable(lvt-labsim main.cpp)
target_link_libraries(lvt-labsim PRIVATE labsim_core lvt::runtime CLI11::CLI11 tomlplusplus::tomlplusplus)
lvt_set_warnings(lvt-labsim)
