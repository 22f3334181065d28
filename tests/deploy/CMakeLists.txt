# What `lvt install` puts on a lab machine (issue 16, docs/operations.md "systemd").
if(TARGET lvt)
  add_test(NAME deploy/install
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh $<TARGET_FILE:lvt>)
  set_tests_properties(deploy/install PROPERTIES TIMEOUT 120 LABELS deploy)
endif()
