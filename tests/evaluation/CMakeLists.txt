lvt_add_test(NAME evaluation/floor_scoring SOURCES floor_scoring_test.cpp LIBS lvt::evaluation TIMEOUT 60)
