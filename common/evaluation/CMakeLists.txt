# lvt::evaluation — how results are judged against the virtual lab's truth, shared by
# `lvt demo` and the accuracy tests so that a figure means the same wherever it is printed:
# error statistics, the fit of a body's nominal model to true marker positions (the scoring
# datum), pose errors, the thesis' floor-referenced scoring (6.2.2), and the unit model the virtual lab was built with. Above sim (it reads
# the truth); no DDS, no files, no printing.
lvt_add_library(NAME evaluation
  SOURCES statistics.cpp truth_fit.cpp true_unit_model.cpp floor_scoring.cpp
  PUBLIC_LIBS Eigen3::Eigen lvt::geometry lvt::calibration lvt::sim
  PRIVATE_LIBS lvt::photogrammetry)
