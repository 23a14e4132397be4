// Study files: a base scenario, distributions for some of its numeric keys, a sample count
// and a seed (docs/montecarlo.md has the file format).
//
// Usage:
//   Study study = Study::FromFile("scenarios/paper-robustness.study.toml");  // ParseError
//   for (int64_t k = 0; k < study.samples(); ++k) {
//     std::vector<double> x = study.Draw(k);               // one value per study.keys()
//     planner::ScenarioDocument doc = study.Resolve(k);    // base scenario with x applied
//     ...
//   }
//
// Sample k draws from its own generator, std::mt19937_64 seeded with SampleSeed(seed, k),
// and the keys are drawn in sorted order. A sample therefore depends on (study, k) only:
// not on the order samples are run in, the number of threads or ranks, or the other
// samples, so `recap simulate --study S --sample K` replays any one of them. The variates
// are computed here from the generator's raw 64-bit output (not with std:: distributions,
// whose algorithms differ between standard libraries), so a study gives the same samples
// on every platform.
//
// Pitfalls:
// - Values are in file units (degrees for *_deg keys), like ScenarioDocument::SetNumber.
// - A normal or log-normal draw can leave a key's allowed range (a negative mass): that
//   sample is not an error of the study but an INVALID run (runner.h). Use truncated-normal
//   to keep draws inside the range.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "recap/planner/scenario_io.h"

namespace recap::studies {

enum class DistributionKind {
  kUniform,
  kNormal,
  kTruncatedNormal,
  kLogNormal,
  kChoice,
  kUniformInteger,  // every integer in [a, b] equally likely (integer keys: control.noise_seed)
};

// One [distributions] entry, in file units.
struct Distribution {
  std::string key;  // "target.mass" or "chaser.links.mass[2]"
  DistributionKind kind = DistributionKind::kUniform;
  double a = 0.0, b = 0.0;  // uniform, uniform-integer: min, max; (truncated) normal: mean, sd;
                            // log-normal: mu, sigma of the underlying normal
  double min = 0.0, max = 0.0;  // truncated-normal bounds
  std::vector<double> values, weights;  // choice (weights sum to 1 after loading)

  // The parameters as the file spells them: `dist = "normal", mean = 50, sd = 5`.
  std::string Describe() const;
};

// The seed of sample k's generator: splitmix64(seed ^ (k * golden ratio)), which gives
// unrelated streams for neighbouring k and seeds.
uint64_t SampleSeed(uint64_t study_seed, int64_t sample);

// The variates of one sample. std::mt19937_64's output sequence is fixed by the C++
// standard; the transformations below are ours, so they are the same everywhere.
class SampleGenerator {
 public:
  explicit SampleGenerator(uint64_t seed) : engine_(seed) {}
  double Uniform();  // [0, 1), 53 random bits
  double Normal();   // standard normal: Box-Muller on two uniforms (the second is unused)

 private:
  std::mt19937_64 engine_;
};

// One draw of `d` from the generator's next outputs.
double DrawValue(const Distribution& d, SampleGenerator& gen);

class Study {
 public:
  // Throws common::ParseError naming the file, line, column, key and the allowed values.
  static Study FromFile(const std::string& path);
  static Study FromString(const std::string& text, const std::string& source_name,
                          const std::string& base_dir);
  // A study built in code (recap tune --spread): `base` with `distributions` (file units,
  // checked as a file's are: numeric keys, extreme values allowed), named `source_name`.
  // Throws common::ParseError.
  static Study FromDistributions(planner::ScenarioDocument base,
                                 std::vector<Distribution> distributions, int64_t samples,
                                 uint64_t seed, const std::string& source_name);

  const std::string& source_name() const { return source_name_; }
  const std::string& text() const { return text_; }  // the study file as read
  const std::string& scenario_path() const { return scenario_path_; }
  int64_t samples() const { return samples_; }
  uint64_t seed() const { return seed_; }
  const std::vector<std::string>& overrides() const { return overrides_; }  // [study] set
  // Sorted by key: the draw order and the column order of runs.csv.
  const std::vector<Distribution>& distributions() const { return distributions_; }
  std::vector<std::string> keys() const;
  // The base scenario with the [study] set overrides applied (validated at load).
  const planner::ScenarioDocument& base() const { return base_; }

  // Sample k's values, one per key, in file units.
  std::vector<double> Draw(int64_t sample) const;
  // The base with Draw(sample) applied. Throws common::ParseError when a value is out of
  // the key's range; Build() may still reject cross-key problems.
  planner::ScenarioDocument Resolve(int64_t sample) const;
  planner::ScenarioDocument Resolve(const std::vector<double>& values) const;
  // Another scenario with `values` (one per key) applied: what robust tuning runs
  // (recap tune --study), the same sample on the tuned scenario.
  planner::ScenarioDocument ApplyTo(planner::ScenarioDocument doc,
                                    const std::vector<double>& values) const;

  // One canonical line per setting (samples, seed, set, each distribution, the base
  // scenario's hash): what a result folder records to refuse a changed study.
  std::vector<std::string> Fingerprint() const;

 private:
  std::string source_name_, text_, scenario_path_;
  int64_t samples_ = 0;
  uint64_t seed_ = 0;
  std::vector<std::string> overrides_;
  std::vector<Distribution> distributions_;
  planner::ScenarioDocument base_;
};

}  // namespace recap::studies
