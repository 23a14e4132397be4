#include "recap/planner/observation_log.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "recap/common/format.h"

namespace recap::planner {

using common::FormatNumber;
namespace {

double WrapAngle(double a) { return std::remainder(a, 2.0 * M_PI); }

void CheckOptions(const ObservationOptions& o) {
  if (!(o.rate_hz > 0.0) || !std::isfinite(o.rate_hz)) {
    throw std::invalid_argument("observation rate must be positive (got " +
                                FormatNumber(o.rate_hz) + " Hz)");
  }
  if (!(o.noise_position >= 0.0) || !(o.noise_angle >= 0.0)) {
    throw std::invalid_argument("observation noise sigmas must be >= 0");
  }
}

}  // namespace

std::string ObservationCsv(const RunResult& result, const Scenario& scenario,
                           const ObservationOptions& options) {
  CheckOptions(options);
  if (std::abs(scenario.run.output_rate - options.rate_hz) > 1e-9 * options.rate_hz) {
    throw std::invalid_argument("observations at " + FormatNumber(options.rate_hz) +
                                " Hz need run.output_rate = " + FormatNumber(options.rate_hz));
  }
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  const dynamics::Robot& robot = scenario.model.robot;
  std::string out =
      "t_s,target_x_m,target_y_m,target_attitude_rad,tip_1_x_m,tip_1_y_m,link_1_angle_rad,"
      "tip_2_x_m,tip_2_y_m,link_2_angle_rad\n";
  for (const Sample& s : result.samples) {
    if (s.at_event) continue;
    // The dwell end and the final sample may fall off the grid: a fixed-rate recorder
    // would not have them.
    const double index = s.t * options.rate_hz;
    if (std::abs(index - std::round(index)) > 1e-6) continue;
    // Draw in a fixed order so the log depends on the seed alone.
    const double nx = unit(rng), ny = unit(rng), na = unit(rng);
    common::AppendNumber(out, s.t);
    out += ',';
    common::AppendNumber(out, s.target.x() + options.noise_position * nx);
    out += ',';
    common::AppendNumber(out, s.target.y() + options.noise_position * ny);
    out += ',';
    common::AppendNumber(out, WrapAngle(s.target.z() + options.noise_angle * na));
    for (int k = 0; k < dynamics::kNumArms; ++k) {
      // MODEL.md 2: psi_k,last = theta0 + pi/2 + sum of the arm's joint angles.
      double angle = s.base.z() + M_PI / 2;
      for (int j = 0; j < robot.NumLinks(k); ++j) {
        angle += s.joints(robot.JointOffset(k) - dynamics::kBaseDof + j);
      }
      out += ',';
      common::AppendNumber(out, s.tip[k].x());
      out += ',';
      common::AppendNumber(out, s.tip[k].y());
      out += ',';
      common::AppendNumber(out, WrapAngle(angle));
    }
    out += '\n';
  }
  return out;
}

nlohmann::json ObservationSidecar(const Scenario& scenario, const ObservationOptions& options) {
  CheckOptions(options);
  const dynamics::Model& m = scenario.model;
  nlohmann::json j;
  j["format"] = "recap observations 1";
  j["scenario"] = scenario.name;
  j["rate_hz"] = options.rate_hz;
  j["noise"] = {{"position_m", options.noise_position},
                {"angle_rad", options.noise_angle},
                {"seed", options.seed}};
  j["geometry"] = {{"target_radius_m", m.target.radius},
                   {"tip_radius_m", {m.robot.arms[0].tip_radius, m.robot.arms[1].tip_radius}}};
  j["contact_law"] =
      m.contact.law == dynamics::NormalLaw::kSpringDamper ? "spring-damper" : "hunt-crossley";
  // The values known apart from the log (for a simulated log, all of them); the estimator
  // also reads the older name "truth".
  j["known_values"] = {{"mass_kg", m.target.mass},
                {"inertia_kg_m2", m.target.inertia},
                {"friction", m.contact.friction},
                {"stiffness_n_per_m", m.contact.stiffness},
                {"damping_n_s_per_m", m.contact.damping},
                {"regularization_m_per_s", m.contact.regularization}};
  return j;
}

}  // namespace recap::planner
