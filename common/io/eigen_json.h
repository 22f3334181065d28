// Eigen values in the project's JSON files: a matrix is an array of rows, a vector a flat
// array (docs/calibration.md). One definition, so every file writes them the same way.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace lvt::io {

inline nlohmann::json MatrixJson(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

inline nlohmann::json VectorJson(const Eigen::VectorXd& v) {
  nlohmann::json out = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

}  // namespace lvt::io
