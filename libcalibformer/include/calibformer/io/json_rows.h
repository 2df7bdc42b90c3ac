#pragma once
/// @file Matrices as JSON arrays of rows, the form every calibformer JSON file uses.
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calibformer/geometry/pose_error.h"

namespace calibformer::io {

/// [[m00, m01, ...], [m10, ...], ...]; doubles round-trip exactly through nlohmann's dump.
nlohmann::ordered_json json_rows(const Eigen::MatrixXd& m);

/// A user's JSON value as error messages show it: its text, cut after 200 characters, or for a
/// value nested more than 4 arrays or objects deep a description (printing one would recurse as
/// deep as it nests). Example: "[[1,0,0,0],[0,1,0,0]]".
std::string json_excerpt(const nlohmann::json& value);

/// {"translation_cm": {mean, x, y, z, median, p95, l2_mean}, "rotation_deg": {mean, roll, pitch,
/// yaw, median, p95, geodesic_mean}}: the schema of every error block (eval's metrics.json,
/// refine's result.json).
nlohmann::ordered_json error_summary_json(const geometry::ErrorSummary& summary);

}  // namespace calibformer::io
