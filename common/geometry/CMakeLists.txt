lvt_add_library(NAME geometry
  SOURCES
    rotation.cpp
    polar_decomposition.cpp
    rigid_transform.cpp
    row_major.cpp
    small_solve.cpp
  PUBLIC_LIBS Eigen3::Eigen
)
