lvt_add_library(NAME photogrammetry
  SOURCES
    camera_model.cpp
    lut_correction.cpp
    triangulation.cpp
    rigid_body.cpp
    direct_pose.cpp
    robust_rigid_body.cpp
    reflections.cpp
    chi_square.cpp
    opencv_lens.cpp
    intensity_correction.cpp
  PUBLIC_LIBS lvt::geometry
)
