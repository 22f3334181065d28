# lvt::sim — the virtual lab (issue 4, docs/virtual-lab.md). Eigen, and the lab config
# (lvt::config) in spec_toml.cpp to read the [sim] table; no DDS, no logging, no
# photogrammetry/ or calibration/ (it must not share the software's formulas).
lvt_add_library(NAME sim
  SOURCES spec_toml.cpp selspot_sensor.cpp mirror_unit.cpp scene.cpp lab.cpp calibration_run.cpp effects.cpp
  PUBLIC_LIBS Eigen3::Eigen lvt::config)
