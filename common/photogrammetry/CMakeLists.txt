lvt_add_library(NAME photogrammetry
  SOURCES
    camera_model.cpp
    lut_correction.cpp
    triangulation.cpp
    rigid_body.cpp
    direct_pose.cpp
  PUBLIC_LIBS lvt::geometry
)
