// Unit conversions used across the layers. Internally everything is SI with angles in
// radians; files and scenario keys name their unit (_deg, _deg_s) and convert at the edge.
//
//   s.control.theta_h = 40 * kDegToRad;           // a scenario default given in degrees
//   row.Number(p.target_rate * kRadToDeg);        // timeseries.csv's target_spin_deg_s
//
// Pitfall: x * kRadToDeg and x * 180 / pi differ in the last bit for some x (one rounding
// against two); code that must reproduce earlier files bit for bit keeps its own order.
#pragma once

#include <numbers>

namespace recap::common {

inline constexpr double kDegToRad = std::numbers::pi / 180.0;  // [rad/deg]
inline constexpr double kRadToDeg = 180.0 / std::numbers::pi;  // [deg/rad]

}  // namespace recap::common
