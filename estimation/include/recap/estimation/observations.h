// An observation log (docs/estimation.md): the target's pose from motion capture and each
// arm's tip centre and last-link angle from the encoders, sampled in time, plus a sidecar
// with the contact geometry and, for a simulated log, the truth.
//
//   ObservationLog log = ReadObservationLog("results/paper/observations.csv");
//   // reads observations.json beside it when it exists
//   log.meta.target_radius ...; log.samples.size() ...
//
// Columns (any order; units in the names): t_s, target_x_m, target_y_m,
// target_attitude_rad, and for k = 1, 2: tip_k_x_m, tip_k_y_m, link_k_angle_rad; optional
// tip_k_vx_m_s, tip_k_vy_m_s, link_k_rate_rad_s (then used as the interpolation slopes).
// Angles in degrees are read when declared: columns named *_deg (target_attitude_deg,
// link_k_angle_deg, link_k_rate_deg_s) or "units": {"angle": "deg"} in the sidecar; radian
// columns whose values can only be degrees are refused with that advice.
// Angles may be wrapped or already unwrapped: the reader unwraps each angle column in time.
// A row with an empty or NaN cell (a motion-capture dropout) is a missing observation: it
// is skipped and counted (ObservationLog::skipped_lines); any other bad cell is an error
// naming the file, line and column. The file is RFC 4180 CSV (recap/common/csv.h): cells
// may be quoted, lines end in LF or CRLF, lines starting with '#' between rows are comments
// and spaces around cells are ignored; malformed quoting is an error at file:line:col.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace recap::estimation {

inline constexpr int kArms = 2;

// Physical values of the unknowns, SI units.
struct PhysicalParams {
  double mass = NAN;            // m_t [kg]
  double inertia = NAN;         // I_t [kg m^2]
  double friction = NAN;        // mu [-]
  double stiffness = NAN;       // K_n [N/m]
  double damping = NAN;         // C_n [N s/m]
  double regularization = NAN;  // epsilon [m/s]
};

struct ObservationMeta {
  double target_radius = NAN;                  // r_t [m]
  std::array<double, kArms> tip_radius{NAN, NAN};  // r_e per arm [m]
  double rate_hz = NAN;
  double noise_position = NAN;  // sigma as recorded in the sidecar [m]; NAN: unknown
  double noise_angle = NAN;     // [rad]
  std::uint64_t seed = 0;
  std::string scenario;
  // The sidecar's "known_values" block (older files: "truth"): the values known apart from
  // the log, every one for a simulated log, e.g. a calibrated K_n and C_n for a real one.
  std::optional<PhysicalParams> truth;
};

enum class AngleUnit { kUndeclared, kRadians, kDegrees };
AngleUnit ParseAngleUnit(const std::string& name);  // "rad", "deg"; throws invalid_argument

struct ArmObservation {
  Eigen::Vector2d tip = Eigen::Vector2d::Zero();  // centre of the tip sphere [m]
  double angle = 0.0;                              // absolute angle of the last link [rad]
  bool has_velocity = false;
  Eigen::Vector2d tip_velocity = Eigen::Vector2d::Zero();
  double rate = 0.0;
};

struct ObservationSample {
  double t = 0.0;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  // x, y, attitude (unwrapped) [m, rad]
  std::array<ArmObservation, kArms> arms;
};

struct ObservationLog {
  std::vector<ObservationSample> samples;  // strictly increasing t
  ObservationMeta meta;
  std::vector<int> skipped_lines;  // file lines of the dropout rows skipped (1-based)
  bool angles_in_degrees = false;  // the file's angles were degrees (converted to radians)
};

// Throws std::invalid_argument naming the file, line and column of a malformed log (a
// common::ParseError, "file:line: ..." or "file:line:col: ...", when it is at a line).
// `unit`: the angle unit declared outside the file (the sidecar, an option); a column's own
// suffix (_rad, _deg) must agree with it.
ObservationLog ParseObservationCsv(const std::string& text, const std::string& source = "log",
                                   AngleUnit unit = AngleUnit::kUndeclared);
void ApplySidecar(const nlohmann::json& sidecar, ObservationMeta* meta,
                  const std::string& source = "sidecar");
// The sidecar's declared angle unit ("units": {"angle": "deg"}), else kUndeclared.
AngleUnit SidecarAngleUnit(const nlohmann::json& sidecar, const std::string& source = "sidecar");
// Reads `csv_path` and, when it exists, the sidecar with the same stem and .json. `unit`
// (e.g. from --angle-unit) overrides the sidecar's declaration.
ObservationLog ReadObservationLog(const std::string& csv_path,
                                  AngleUnit unit = AngleUnit::kUndeclared);

}  // namespace recap::estimation
