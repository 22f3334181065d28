# lvt::io — file formats shared between tools: the calibration-data observations and the
# simulated truth beside them (docs/calibration-data.md), the unit calibration files (a unit's
# file holds a calibration::UnitModel, hence lvt::calibration), the
# cameras and observations of `lvt triangulate` (docs/cli-triangulate.md), and the motion-capture
# exports C3D, TRC and CSV (docs/formats.md).
lvt_add_library(NAME io
  SOURCES calibration_data.cpp calibration_data_rows.cpp calibration_data_writer.cpp
    calibration_truth.cpp text_fields.cpp csv.cpp unit_calibration.cpp
    triangulation_input.cpp json_places.cpp motion_export.cpp c3d_writer.cpp trc_writer.cpp motion_csv.cpp
  PUBLIC_LIBS Eigen3::Eigen lvt::calibration lvt::photogrammetry lvt::config
  PRIVATE_LIBS nlohmann_json::nlohmann_json)
