# lvt::calibration: DLT, 6-DOF resection, mirror model, LVT calibration (thesis ch. 4, 5, 6.2).
# Pure mathematics: no DDS, no files, no logging. Ceres lives only in the *_refine.cpp and
# lvt_bundle.cpp translation units (auto-diff is costly to compile).
lvt_add_library(NAME calibration
  SOURCES
    dlt.cpp
    floor_plane.cpp
    internal_calibration.cpp
    intensity_calibration.cpp
    mirror_model.cpp
    resection.cpp
    resection_refine.cpp
    lvt_calibration.cpp
    lvt_bundle.cpp
    lvt_bundle_covariance.cpp
    lvt_problem_builder.cpp
  PUBLIC_LIBS lvt::photogrammetry lvt::geometry Eigen3::Eigen
  PRIVATE_LIBS Ceres::ceres
)
