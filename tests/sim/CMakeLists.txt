# Virtual lab tests (issue 4). No DDS here; the labsim service tests use domains 50-69.
lvt_add_test(NAME sim/spec SOURCES spec_test.cpp LIBS lvt::sim TIMEOUT 60)
lvt_add_test(NAME sim/sensor SOURCES sensor_test.cpp LIBS lvt::sim TIMEOUT 120)
lvt_add_test(NAME sim/mirror_geometry SOURCES mirror_geometry_test.cpp LIBS lvt::sim TIMEOUT 60)
lvt_add_test(NAME sim/servo_encoder SOURCES servo_encoder_test.cpp LIBS lvt::sim TIMEOUT 120)
lvt_add_test(NAME sim/lab SOURCES lab_test.cpp LIBS lvt::sim TIMEOUT 240)
if(TARGET labsim_core)
  lvt_add_test(NAME sim/labsim SOURCES labsim_test.cpp LIBS labsim_core TIMEOUT 120 REAL_TIME)
endif()
