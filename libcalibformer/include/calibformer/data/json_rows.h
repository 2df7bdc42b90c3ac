#pragma once
/// @file Matrices as JSON arrays of rows, the form every calibformer JSON file uses.
#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace calibformer::data {

/// [[m00, m01, ...], [m10, ...], ...]; doubles round-trip exactly through nlohmann's dump.
nlohmann::ordered_json json_rows(const Eigen::MatrixXd& m);

}  // namespace calibformer::data
