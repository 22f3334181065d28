# Checks across the services that need none of them running: the DDS-free readers of their
# [services.*] sections (what `lvt check-config` calls).
if(TARGET tracker_options AND TARGET camera_gateway_options AND TARGET mirror_controller_options)
  lvt_add_test(NAME services/config_checks SOURCES config_checks_test.cpp
    LIBS tracker_options camera_gateway_options mirror_controller_options TIMEOUT 60)
endif()
