// Observation logs of the paper's simulation (MODEL.md 7.1) at 100 Hz, whose truth is
// known: m_t = 50 kg, I_t = 3.0625 kg m^2, mu = 0.1, K_n = 900 N/m, C_n = 6 N s/m.
#pragma once

#include <cstdint>

#include "recap/estimation/observations.h"
#include "recap/planner/observation_log.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::estimation::testing {

inline constexpr double kDeg = M_PI / 180.0;

inline planner::Scenario Paper100Hz() {
  planner::Scenario sc = planner::PaperSimulationScenario();
  sc.run.output_rate = 100.0;
  return sc;
}

inline ObservationLog LogOf(const planner::Scenario& sc, const planner::RunResult& run,
                            double sigma_position, double sigma_angle, std::uint64_t seed) {
  planner::ObservationOptions o;
  o.rate_hz = sc.run.output_rate;
  o.noise_position = sigma_position;
  o.noise_angle = sigma_angle;
  o.seed = seed;
  ObservationLog log = ParseObservationCsv(planner::ObservationCsv(run, sc, o));
  ApplySidecar(planner::ObservationSidecar(sc, o), &log.meta);
  return log;
}

inline const planner::RunResult& PaperRun() {
  static const planner::RunResult r = planner::Simulate(Paper100Hz());
  return r;
}

inline ObservationLog PaperLog(double sigma_position = 0, double sigma_angle = 0,
                               std::uint64_t seed = 1) {
  return LogOf(Paper100Hz(), PaperRun(), sigma_position, sigma_angle, seed);
}

}  // namespace recap::estimation::testing
