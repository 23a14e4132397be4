// An observation log of a simulated run, as a motion-capture system and the arms'
// encoders would record it (docs/estimation.md): what `recap estimate` fits.
//
//   ObservationOptions o{.rate_hz = 100, .noise_position = 1e-3, .noise_angle = 0.5 * kDeg};
//   Scenario s = ...;  s.run.output_rate = o.rate_hz;   // samples on the observation grid
//   RunResult r = Simulate(s);
//   std::string csv = ObservationCsv(r, s, o);          // observations.csv
//   nlohmann::json side = ObservationSidecar(s, o);     // observations.json: geometry,
//   known_values
//
// Rows are the simulation's output samples on the grid t = i / rate_hz (samples taken at
// located events are dropped), so the run must use run.output_rate == rate_hz: sampling
// exactly at the rate is then free and needs no resampling. Gaussian noise of the given
// sigmas (a fixed-seed std::mt19937_64, so a seed gives the same log everywhere) is added
// to the motion-capture columns, the target's position and attitude; the tips come from
// the encoders and the base pose and are written exact. Angles are wrapped to (-pi, pi]
// as a motion-capture system and an angle sensor report them.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner {

struct ObservationOptions {
  double rate_hz = 100.0;       // sampling rate; the run's output_rate must equal it
  double noise_position = 0.0;  // sigma of the target position noise [m]
  double noise_angle = 0.0;     // sigma of the target attitude noise [rad]
  std::uint64_t seed = 1;
};

// Throws std::invalid_argument when the options are out of range (rate <= 0, sigma < 0) or
// the run was not sampled at rate_hz.
std::string ObservationCsv(const RunResult& result, const Scenario& scenario,
                           const ObservationOptions& options);
// Sampling, noise, seed, contact geometry (r_t, r_e) and the known values ("known_values":
// m_t, I_t, mu, K_n, C_n, epsilon) of the scenario.
nlohmann::json ObservationSidecar(const Scenario& scenario, const ObservationOptions& options);

}  // namespace recap::planner
