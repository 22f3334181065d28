# camera-gateway@U tests (issue 6). DDS domains 80-84: processes 80 (live), 82 (replay), 83 (refused configs); gateway (in process) 81.
lvt_add_test(NAME camera_gateway/correction SOURCES correction_test.cpp LIBS camera_gateway_core TIMEOUT 60)
lvt_add_test(NAME camera_gateway/gateway SOURCES gateway_test.cpp LIBS camera_gateway_dds TIMEOUT 90)
if(TARGET lvt-labsim)
  lvt_add_test(NAME camera_gateway/processes SOURCES processes_test.cpp
    LIBS camera_gateway_core lvt::runtime lvt::dds lvt::io lvt::sim TIMEOUT 180 REAL_TIME)
  add_dependencies(test_camera_gateway_processes lvt-labsim lvt-camera-gateway)
endif()
