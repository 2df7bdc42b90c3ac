#pragma once
/// @file Matrices as JSON arrays of rows, the form every calibformer JSON file uses.
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calibformer/geometry/pose_error.h"

namespace calibformer::data {

/// [[m00, m01, ...], [m10, ...], ...]; doubles round-trip exactly through nlohmann's dump.
nlohmann::ordered_json json_rows(const Eigen::MatrixXd& m);

/// {"translation_cm": {mean, x, y, z, median, p95, l2_mean}, "rotation_deg": {mean, roll, pitch,
/// yaw, median, p95, geodesic_mean}}: the schema of every error block (eval's metrics.json,
/// refine's result.json).
nlohmann::ordered_json error_summary_json(const geometry::ErrorSummary& summary);

}  // namespace calibformer::data
