lvt_add_test(NAME mcap/container
  SOURCES container_test.cpp spec_bytes_test.cpp recovery_test.cpp
  LIBS lvt::mcap TIMEOUT 120)
