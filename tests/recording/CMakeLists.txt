lvt_add_test(NAME recording/idl_texts SOURCES idl_texts_test.cpp LIBS lvt::recording TIMEOUT 60)
