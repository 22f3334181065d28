lvt_add_test(NAME geometry/rotation SOURCES rotation_test.cpp LIBS lvt::geometry TIMEOUT 60)
lvt_add_test(NAME geometry/polar_decomposition SOURCES polar_decomposition_test.cpp LIBS lvt::geometry TIMEOUT 60)
lvt_add_test(NAME geometry/rigid_transform SOURCES rigid_transform_test.cpp LIBS lvt::geometry TIMEOUT 60)
lvt_add_test(NAME geometry/row_major SOURCES row_major_test.cpp LIBS lvt::geometry TIMEOUT 60)
