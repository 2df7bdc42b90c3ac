#pragma once
/// @file Angle unit factors, defined once: radians inside, degrees in reports and flags
/// (docs/frames.md).

namespace calibformer {

inline constexpr double kPi = 3.14159265358979323846;
/// Degrees to radians: `angle_rad = angle_deg * kDegToRad`.
inline constexpr double kDegToRad = kPi / 180.0;
/// Radians to degrees: `angle_deg = angle_rad * kRadToDeg`.
inline constexpr double kRadToDeg = 180.0 / kPi;

}  // namespace calibformer
