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
// Angles may be wrapped: the reader unwraps each angle column in time.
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
  std::optional<PhysicalParams> truth;  // a simulated log only
};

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
};

// Throws std::invalid_argument naming the file, line and column of a malformed log.
ObservationLog ParseObservationCsv(const std::string& text, const std::string& source = "log");
void ApplySidecar(const nlohmann::json& sidecar, ObservationMeta* meta,
                  const std::string& source = "sidecar");
// Reads `csv_path` and, when it exists, the sidecar with the same stem and .json.
ObservationLog ReadObservationLog(const std::string& csv_path);

}  // namespace recap::estimation
