// Tuning of the capture controller (tuning.h): the objective ranks runs as documented;
// parameters are scenario keys with the schema's units, ranges and tuning ranges; robust
// tuning over a study evaluates the study's own samples (the mean of `recap montecarlo`'s
// runs at each point, common random numbers, any thread count); tuning paper-simulation does
// no worse than the paper's parameters; the landscape grid matches direct simulations; the
// output files name keys and metrics as the other files do.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <sstream>

#include "recap/common/format.h"
#include "recap/planner/metrics.h"
#include "recap/planner/scenario.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "recap/studies/runner.h"
#include "recap/studies/study.h"
#include "recap/tuning/tuning.h"
#include "recap/tuning/tuning_io.h"

namespace recap::tuning {
namespace {

using planner::Outcome;
using planner::RunResult;
using planner::Scenario;
using planner::ScenarioDocument;

constexpr double kPaperCaptureTime = 45.362;  // MODEL.md 7.1, the paper's θ_h = 40°, k_h = 10
const std::string kScenarios = std::string(RECAP_SOURCE_DIR) + "/scenarios";

ScenarioDocument Paper() {
  return ScenarioDocument::FromFile(kScenarios + "/paper-simulation.toml");
}

// A small study around paper-simulation: the target's mass and spin uncertain.
std::string SmallStudyText(const std::string& set = "") {
  return "[study]\nscenario = \"paper-simulation.toml\"\nsamples = 3\nseed = 7\n" +
         (set.empty() ? std::string() : "set = [\"" + set + "\"]\n") +
         "[distributions]\n"
         "\"target.mass\" = { dist = \"uniform\", min = 45.0, max = 55.0 }\n"
         "\"target.spin_deg_s\" = { dist = \"uniform\", min = 8.0, max = 12.0 }\n";
}
std::shared_ptr<const studies::Study> SmallStudy(const std::string& set = "") {
  return std::make_shared<studies::Study>(
      studies::Study::FromString(SmallStudyText(set), "small.study.toml", kScenarios));
}

TEST(CaptureObjective, IsTheCaptureTimeForACaptureAndRanksFailuresByRemainingMotion) {
  const Scenario s = planner::PaperSimulationScenario();
  RunResult captured;
  captured.outcome = Outcome::kCaptured;
  captured.capture_time = 44.0;
  EXPECT_DOUBLE_EQ(CaptureObjective(captured, s), 44.0);

  // Initial relative speed |ω_t0| r_t = 10°/s · 0.35 m.
  const double v0 = 10 * M_PI / 180 * 0.35;
  RunResult slow;
  slow.outcome = Outcome::kTimeout;
  slow.final_relative_speed = 0.1 * v0;
  RunResult fast = slow;
  fast.final_relative_speed = 0.5 * v0;
  EXPECT_NEAR(CaptureObjective(slow, s), 120 + 120 * 0.1, 1e-9);
  EXPECT_NEAR(CaptureObjective(fast, s), 120 + 120 * 0.5, 1e-9);
  // Half the spin left counts like half the initial speed.
  RunResult spinning;
  spinning.outcome = Outcome::kEscaped;
  spinning.final_target_spin = -5 * M_PI / 180;
  EXPECT_NEAR(CaptureObjective(spinning, s), 120 + 60, 1e-9);
  RunResult fault;
  fault.outcome = Outcome::kFault;
  EXPECT_DOUBLE_EQ(CaptureObjective(fault, s), 360.0);
  EXPECT_GT(CaptureObjective(fault, s), CaptureObjective(fast, s));
}

TEST(SoftCaptureTime, CountsTimeWeightedByEnergyOverEnergyPlusThreshold) {
  // A target spinning at a constant rate for 10 s keeps E = E0: weight 1/(1 + f) throughout.
  const Scenario s = planner::PaperSimulationScenario();
  RunResult run;
  run.outcome = Outcome::kCaptured;
  for (int k = 0; k <= 100; ++k) {
    planner::Sample x;
    x.t = 0.1 * k;
    x.target_rate = 0.2;
    run.samples.push_back(x);
  }
  EXPECT_NEAR(SoftCaptureTime(run, s, 0.01), 10.0 / 1.01, 1e-9);
  // A run that ends without capture counts its last state until t_max.
  run.outcome = Outcome::kTimeout;
  EXPECT_NEAR(SoftCaptureTime(run, s, 0.01), 120.0 / 1.01, 1e-9);
  // The target at rest relative to a chaser moving with it: weight 0 after the first sample.
  for (planner::Sample& x : run.samples) {
    if (x.t > 0) x.target_rate = 0;
  }
  run.outcome = Outcome::kCaptured;
  EXPECT_NEAR(SoftCaptureTime(run, s, 0.01), 0.5 * 0.1 / 1.01, 1e-9);
}

TEST(SoftCaptureTime, TakenAsTheRunGoesEqualsTheIntegralOverTheSamplesItWouldHaveKept) {
  // The Ipopt surrogate's runs keep no samples: the sink integrates them as they come.
  Scenario s = planner::PaperSimulationScenario();
  s.run.t_max = 8.0;  // three impacts, then TIMEOUT: the tail until t_max counts too
  const RunResult recorded = planner::Simulate(s);
  SoftCaptureTimeIntegral integral(s, 0.01);
  planner::SimulationOptions o;
  o.record_samples = false;
  o.sample_sink = &integral;
  const RunResult bare = planner::Simulate(s, o);
  ASSERT_EQ(bare.outcome, Outcome::kTimeout);
  EXPECT_TRUE(bare.samples.empty());
  EXPECT_EQ(integral.Value(bare), SoftCaptureTime(recorded, s, 0.01));
  // Energy is taken out by the impacts: the integral is below the run's length.
  EXPECT_LT(integral.Value(bare), s.run.t_max);
  EXPECT_GT(integral.Value(bare), 0.5 * s.run.t_max);
}

TEST(Parameters, AreScenarioKeysWithTheShortNamesAsAliasesAndTheSchemasTuningRange) {
  EXPECT_EQ(ParameterKey("theta_h"), "control.theta_h_deg");
  EXPECT_EQ(ParameterKey("control.theta_h_deg"), "control.theta_h_deg");
  EXPECT_EQ(ParameterKey("theta_p"), "control.theta_p_deg");
  EXPECT_EQ(ParameterKey("k_h"), "control.k_h");
  EXPECT_EQ(ParameterKey("approach_speed"), "control.approach_speed");
  // Any real number key of the scenario, with bounds given.
  EXPECT_EQ(ParameterKey("control.v_max"), "control.v_max");
  try {
    ParameterKey("theta");
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("theta_h (control.theta_h_deg)"), std::string::npos)
        << e.what();
  }
  const ParameterRange h = DefaultRange("theta_h");
  EXPECT_EQ(h.key, "control.theta_h_deg");
  EXPECT_EQ(h.lower, 5.0);
  EXPECT_EQ(h.upper, 90.0);
  EXPECT_EQ(DefaultRange("control.k_h").upper, 20.0);
  EXPECT_THROW(DefaultRange("control.v_max"), std::invalid_argument);  // no tuning range
  EXPECT_EQ(UnitOf("control.theta_h_deg"), "deg");
  EXPECT_EQ(UnitOf("control.approach_speed"), "m/s");
  EXPECT_EQ(UnitOf("control.k_h"), "");
}

TEST(TuningOptions, RejectBoundsOutsideTheSchemasRangeAndKeysTheStudySamples) {
  const ScenarioDocument doc = Paper();
  TuningOptions o;
  o.parameters = {{"control.theta_h_deg", 0.0, 95.0}};
  EXPECT_NE(o.Validate(doc).find("control.theta_h_deg"), std::string::npos);
  EXPECT_NE(o.Validate(doc).find("95"), std::string::npos) << o.Validate(doc);
  o.parameters = {{"control.k_h", 0.5, 20.0}};
  EXPECT_NE(o.Validate(doc).find("control.k_h"), std::string::npos);
  o.parameters = {DefaultRange("k_h"), DefaultRange("control.k_h")};
  EXPECT_NE(o.Validate(doc).find("twice"), std::string::npos);
  o.parameters = {{"control.noise_seed", 1, 5}};  // an integer key
  EXPECT_NE(o.Validate(doc).find("real-valued"), std::string::npos);
  o.parameters = {{"control.v_max", 0.1, 0.3}};
  EXPECT_EQ(o.Validate(doc), "");
  // A key the study samples cannot be tuned as well.
  o.robust.study = SmallStudy();
  o.parameters = {{"target.mass", 40, 60}};
  EXPECT_NE(o.Validate(doc).find("also a distribution"), std::string::npos);
  o.parameters = {DefaultRange("k_h")};
  o.robust.samples = 4;  // the study has 3
  EXPECT_NE(o.Validate(doc).find("has 3"), std::string::npos);
  o.robust.study = nullptr;
  EXPECT_NE(o.Validate(doc).find("need a study"), std::string::npos);
}

TEST(SpreadStudy, BuildsTheDocumentedTruncatedNormalsAroundTheScenario) {
  const ScenarioDocument doc = Paper();
  const studies::Study s = SpreadStudy(doc, {0.1, 0.0, 0.5, 0.2, 0.005}, 8, 3);
  EXPECT_EQ(s.samples(), 8);
  EXPECT_EQ(s.seed(), 3u);
  ASSERT_EQ(s.keys(), (std::vector<std::string>{"contact.friction", "target.mass",
                                                "target.offset", "target.spin_deg_s"}));
  const double mu = doc.GetNumber("contact.friction"), m = doc.GetNumber("target.mass"),
               spin = doc.GetNumber("target.spin_deg_s"), off = doc.GetNumber("target.offset");
  const std::vector<studies::Distribution>& d = s.distributions();
  for (const studies::Distribution& x : d)
    EXPECT_EQ(x.kind, studies::DistributionKind::kTruncatedNormal) << x.key;
  EXPECT_EQ(d[0].a, mu);
  EXPECT_DOUBLE_EQ(d[0].b, 0.5 * mu);
  EXPECT_EQ(d[0].min, 0.0);  // friction 1 - 3 · 0.5 < 0: cut at 0
  EXPECT_DOUBLE_EQ(d[1].b, 0.1 * m);
  EXPECT_DOUBLE_EQ(d[1].min, m - 0.3 * m);
  EXPECT_DOUBLE_EQ(d[1].max, m + 0.3 * m);
  EXPECT_EQ(d[2].a, off);
  EXPECT_EQ(d[2].b, 0.005);  // absolute
  EXPECT_DOUBLE_EQ(d[3].b, 0.2 * std::abs(spin));
  for (int64_t k = 0; k < 8; ++k) {
    const std::vector<double> x = s.Draw(k);
    EXPECT_EQ(x, SpreadStudy(doc, {0.1, 0.0, 0.5, 0.2, 0.005}, 8, 3).Draw(k));
    EXPECT_GE(x[1], d[1].min);
    EXPECT_LE(x[1], d[1].max);
  }
  EXPECT_THROW(SpreadStudy(doc, {}, 8, 3), std::invalid_argument);
  EXPECT_THROW(SpreadStudy(doc, {0.4, 0, 0, 0, 0}, 8, 3), std::invalid_argument);
}

// The mean t_c of the small study's 3 samples with control.k_h = k_h, run the way `recap
// montecarlo` runs them (studies::RunSample), every sample captured.
double StudyMeanCaptureTime(double k_h) {
  const auto study = SmallStudy("control.k_h=" + common::FormatNumber(k_h));
  double sum = 0;
  for (int64_t k = 0; k < study->samples(); ++k) {
    const studies::RunRow row = studies::RunSample(*study, k);
    EXPECT_EQ(row.outcome, "CAPTURED") << "k_h " << k_h << " sample " << k;
    sum += row.metrics[planner::MetricIndex(planner::metric::kCaptureTime)];
  }
  return sum / static_cast<double>(study->samples());
}

TEST(RobustTuning, OverAStudyFindsTheOptimumOfTheStudysMeanAtTheGridPoints) {
  const ScenarioDocument doc = Paper();
  TuningOptions o;
  o.robust.study = SmallStudy();
  o.threads = 2;
  const std::vector<double> k_h = {4, 10, 20};
  const std::vector<LandscapeAxis> axes = {{{"control.k_h", 4, 20}, 3}};
  o.parameters = {axes[0].range};
  // The grid is 4, 12, 20: the middle value of a 3-point axis.
  const std::vector<TuningEvaluation> grid = EvaluateLandscape(doc, axes, o);
  ASSERT_EQ(grid.size(), 3u);
  size_t best = 0, expected_best = 0;
  std::vector<double> expected;
  for (size_t i = 0; i < 3; ++i) {
    const double v = grid[i].values[0];
    expected.push_back(StudyMeanCaptureTime(v));
    EXPECT_EQ(grid[i].samples, 3);
    EXPECT_EQ(grid[i].captured, 3);
    EXPECT_DOUBLE_EQ(grid[i].objective, expected[i]) << "k_h " << v;
    EXPECT_DOUBLE_EQ(grid[i].capture_time, expected[i]);
    if (grid[i].objective < grid[best].objective) best = i;
    if (expected[i] < expected[expected_best]) expected_best = i;
  }
  EXPECT_EQ(best, expected_best);
  // The means differ, so the optimum is a real choice.
  EXPECT_NE(expected[0], expected[2]);

  // Optimising: every evaluation is the study's mean at its point.
  o.optimizer.algorithm = "bobyqa";
  o.optimizer.max_evaluations = 4;
  const TuningResult r = Tune(doc, o);
  EXPECT_DOUBLE_EQ(r.best.objective, StudyMeanCaptureTime(r.best.values[0]));
  EXPECT_DOUBLE_EQ(r.nominal.objective, StudyMeanCaptureTime(10.0));
  EXPECT_LE(r.best.objective, r.nominal.objective);
  EXPECT_EQ(r.best.outcome, "3/3 captured");
}

TEST(RobustTuning, UsesCommonRandomNumbersAndTheSameNumbersOnAnyThreadCount) {
  const ScenarioDocument doc = Paper();
  TuningOptions o;
  o.robust.study = SmallStudy();
  o.robust.samples = 2;  // its first 2 samples
  const std::vector<LandscapeAxis> axes = {{{"control.k_h", 8, 12}, 2}};
  o.threads = 1;
  const std::vector<TuningEvaluation> serial = EvaluateLandscape(doc, axes, o);
  const std::vector<TuningEvaluation> again = EvaluateLandscape(doc, axes, o);
  o.threads = 3;
  const std::vector<TuningEvaluation> parallel = EvaluateLandscape(doc, axes, o);
  ASSERT_EQ(serial.size(), 2u);
  ASSERT_EQ(parallel.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(serial[i].samples, 2);
    EXPECT_EQ(serial[i].objective, again[i].objective);  // the same samples every time
    EXPECT_EQ(serial[i].objective, parallel[i].objective);
    EXPECT_EQ(serial[i].peak_contact_force, parallel[i].peak_contact_force);
    EXPECT_EQ(serial[i].outcome, parallel[i].outcome);
  }
  // The samples are the study's, not the nominal scenario: the objective differs from it.
  TuningOptions nominal;
  EXPECT_NE(EvaluateLandscape(doc, axes, nominal)[0].objective, serial[0].objective);
}

TEST(RobustTuning, RefusesAStudySampleTheScenarioRejects) {
  const ScenarioDocument doc = Paper();
  TuningOptions o;
  o.parameters = {DefaultRange("k_h")};
  o.robust.study = std::make_shared<studies::Study>(studies::Study::FromString(
      "[study]\nscenario = \"paper-simulation.toml\"\nsamples = 5\nseed = 1\n[distributions]\n"
      "\"target.mass\" = { dist = \"normal\", mean = 0.1, sd = 5.0 }\n",
      "negative.study.toml", kScenarios));
  try {
    SampleDocuments(doc, o);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("negative.study.toml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("target.mass"), std::string::npos) << e.what();
  }
}

TuningOptions ThetaHKh(const char* algorithm, int budget) {
  TuningOptions o;
  o.parameters = {DefaultRange("theta_h"), DefaultRange("k_h")};
  o.optimizer.algorithm = algorithm;
  o.optimizer.max_evaluations = budget;
  return o;
}

// An 8-sample study around paper-simulation with the bench's distributions, for the
// shortened-runs tests; theta_h starts at 20 deg, where the samples capture in 8-16 s.
TuningOptions QuantileTuning(double quantile, bool shorten) {
  TuningOptions o;
  o.parameters = {DefaultRange("theta_h"), DefaultRange("k_h")};
  o.optimizer.algorithm = "bobyqa";
  o.optimizer.max_evaluations = 12;
  o.robust.study = std::make_shared<studies::Study>(studies::Study::FromString(
      "[study]\nscenario = \"paper-simulation.toml\"\nsamples = 8\nseed = 7\n"
      "[distributions]\n"
      "\"target.mass\" = { dist = \"normal\", mean = 50.0, sd = 5.0 }\n"
      "\"target.spin_deg_s\" = { dist = \"uniform\", min = 8.0, max = 12.0 }\n"
      "\"contact.friction\" = { dist = \"uniform\", min = 0.08, max = 0.12 }\n",
      "bench.study.toml", kScenarios));
  o.robust.quantile = quantile;
  o.shorten_runs = shorten;
  o.threads = 2;
  return o;
}

// Every evaluation of a shortened quantile tuning against the same point with full runs.
// The values above the limit are penalties of the cut runs, so a model-based optimiser may
// take another path than without shortening; what must hold is each point's own numbers.
// With a constraint, a candidate for the best has its stopped runs run again before the
// search goes on (its peaks decide whether it is feasible); without, they run again only if
// it is the best at the end, and its history row keeps its stopped runs meanwhile.
void ExpectShortenedEvaluationsExact(const TuningOptions& options) {
  SCOPED_TRACE(options.optimizer.algorithm);
  ScenarioDocument doc = Paper();
  doc.SetNumber("control.theta_h_deg", 20.0);
  const bool constrained = std::isfinite(options.constraints.max_joint_torque);
  const TuningResult cut = Tune(doc, options);
  const double t_max = doc.Build().run.t_max, dwell = doc.Build().capture.dwell;
  TuningOptions full_options = options;
  full_options.shorten_runs = false;
  // The same point with full runs: a landscape of one point per axis.
  auto full_at = [&](const std::vector<double>& x) {
    std::vector<LandscapeAxis> axes;
    for (size_t k = 0; k < x.size(); ++k)
      axes.push_back({{options.parameters[k].key, x[k], x[k] + 1e-6}, 1});  // at x[k]
    return EvaluateLandscape(doc, axes, full_options).front();
  };
  int stopped = 0, exact = 0, completed = 0, deferred = 0;
  double best_so_far = cut.nominal.objective;  // nominal: all 8 samples capture at 20 deg
  bool shortened_before = false;
  for (const TuningEvaluation& c : cut.history) {
    const TuningEvaluation f = full_at(c.values);
    const bool is_final_best = c.index == cut.best.index;
    if (c.objective < t_max && c.objective <= best_so_far) {
      best_so_far = c.objective;
      if (constrained || is_final_best) {
        EXPECT_EQ(c.stopped, 0) << "evaluation " << c.index;
      } else if (c.stopped > 0) {
        ++deferred;
      }
    }
    if (shortened_before && c.run_limit == t_max) ++completed;
    shortened_before = shortened_before || c.run_limit < t_max;
    ASSERT_EQ(f.stopped, 0);
    ASSERT_EQ(f.run_limit, t_max);
    stopped += c.stopped;
    if (c.stopped == 0) {  // nothing cut (or run again in full): the same numbers
      EXPECT_EQ(f.objective, c.objective) << "evaluation " << c.index;
      EXPECT_EQ(f.captured, c.captured) << "evaluation " << c.index;
      EXPECT_EQ(f.peak_contact_force, c.peak_contact_force) << "evaluation " << c.index;
    } else if (f.objective <= c.run_limit - dwell) {
      ++exact;  // some samples stopped, but the quantile is below the limit less T_dwell
      EXPECT_EQ(f.objective, c.objective) << "evaluation " << c.index;
      EXPECT_LE(c.captured, f.captured) << "evaluation " << c.index;
    } else {
      // Above it: a stopped sample ranks above t_max, and the point is worse than the best
      // with full runs too.
      EXPECT_GE(c.objective, t_max) << "evaluation " << c.index;
      EXPECT_GT(f.objective, cut.best.objective) << "evaluation " << c.index;
    }
  }
  EXPECT_GT(stopped, 0) << "no run was shortened: the test proves nothing";
  EXPECT_GT(exact, 0) << "no shortened evaluation kept an exact quantile";
  if (constrained) {
    EXPECT_GT(completed, 0) << "no candidate for the best had its stopped runs run again";
  } else {
    EXPECT_GT(deferred, 0) << "no candidate for the best kept stopped runs: proves nothing";
  }
  // The best's numbers are those of full runs, in the history too.
  const TuningEvaluation best = full_at(cut.best.values);
  ASSERT_GE(cut.best.index, 0);
  for (const TuningEvaluation& b : {cut.best, cut.history[static_cast<size_t>(cut.best.index)]}) {
    EXPECT_EQ(b.stopped, 0);
    EXPECT_EQ(b.objective, best.objective);
    EXPECT_EQ(b.captured, best.captured);
    EXPECT_EQ(b.capture_time, best.capture_time);
    EXPECT_EQ(b.peak_contact_force, best.peak_contact_force);
    EXPECT_EQ(b.peak_joint_torque, best.peak_joint_torque);
  }
}

TEST(ShortenedRuns, KeepEveryQuantileBelowTheLimitExactAndTheBestsNumbersThoseOfFullRuns) {
  ExpectShortenedEvaluationsExact(QuantileTuning(0.75, true));
}

TEST(ShortenedRuns, RunACandidatesStoppedRunsAgainAtOnceWhenAConstraintNeedsItsPeaks) {
  TuningOptions options = QuantileTuning(0.75, true);
  options.optimizer.algorithm = "cobyla";
  // A limit no run reaches (the servos clip at tau_max = 50 N m): every point is feasible,
  // but only the full runs' peaks can tell.
  options.constraints.max_joint_torque = 1e3;
  ExpectShortenedEvaluationsExact(options);
}

TEST(ShortenedRuns, NeverCutAMeanOverSamplesOrStartFromAnInfeasibleNominal) {
  ScenarioDocument doc = Paper();
  doc.SetNumber("control.theta_h_deg", 20.0);
  TuningOptions mean = QuantileTuning(-1.0, true);
  mean.robust.samples = 2;
  mean.optimizer.max_evaluations = 6;
  const double t_max = doc.Build().run.t_max;
  for (const TuningEvaluation& e : Tune(doc, mean).history) {
    EXPECT_EQ(e.stopped, 0);
    EXPECT_EQ(e.run_limit, t_max);
  }
  // Nominal: a limit the scenario's own capture breaks gives no run limit until a feasible
  // capture is found (a cut at 1.5 x its t_c could hide a slower, feasible one).
  TuningOptions nominal = ThetaHKh("cobyla", 4);
  const TuningResult free_run = Tune(doc, nominal);
  ASSERT_EQ(free_run.nominal.captured, 1);
  nominal.constraints.max_contact_force = 0.5 * free_run.nominal.peak_contact_force;
  const TuningResult limited = Tune(doc, nominal);
  EXPECT_EQ(limited.history.front().run_limit, t_max);
  EXPECT_LT(free_run.history.back().run_limit, t_max);  // without the limit: shortened
}

TEST(Tune, ThetaHAndKhOnPaperSimulationCaptureNoLaterThanThePaperWithinTheForceLimit) {
  const ScenarioDocument doc = Paper();
  TuningOptions o = ThetaHKh("cobyla", 16);
  o.constraints.max_contact_force = 5.0;  // the paper point peaks at about 3 N
  const TuningResult r = Tune(doc, o);
  EXPECT_EQ(r.nominal.outcome, "CAPTURED");
  EXPECT_NEAR(r.nominal.capture_time, kPaperCaptureTime, 5e-3);
  EXPECT_EQ(r.history.front().values, (std::vector<double>{40.0, 10.0}));  // starts there
  EXPECT_EQ(r.best.outcome, "CAPTURED");
  EXPECT_LE(r.best.capture_time, r.nominal.capture_time);
  EXPECT_LE(r.best.capture_time, kPaperCaptureTime + 5e-3);
  EXPECT_LE(r.best.peak_contact_force, 5.0);
  EXPECT_TRUE(r.feasible);
  EXPECT_LE(static_cast<int>(r.history.size()), 16);
  EXPECT_GE(r.best.values[0], 5.0);
  EXPECT_LE(r.best.values[0], 90.0);
  // Re-simulating the tuned values, set as the scenario keys, reproduces the capture time.
  ScenarioDocument tuned = doc;
  tuned.SetNumber("control.theta_h_deg", r.best.values[0]);
  tuned.SetNumber("control.k_h", r.best.values[1]);
  planner::SimulationOptions sim;
  sim.record_samples = false;
  const RunResult check = planner::Simulate(tuned.Build(), sim);
  EXPECT_EQ(check.outcome, Outcome::kCaptured);
  EXPECT_DOUBLE_EQ(check.capture_time, r.best.capture_time);
}

TEST(Landscape, HasTheGridShapeAndItsPaperPointEqualsADirectSimulation) {
  const ScenarioDocument doc = Paper();
  TuningOptions o;
  const std::vector<LandscapeAxis> axes = {{{"control.theta_h_deg", 40, 60}, 2},
                                           {{"control.k_h", 10, 20}, 3}};
  const std::vector<TuningEvaluation> grid = EvaluateLandscape(doc, axes, o);
  ASSERT_EQ(grid.size(), 6u);
  const double expected[6][2] = {{40, 10}, {40, 15}, {40, 20}, {60, 10}, {60, 15}, {60, 20}};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(grid[i].index, i);
    EXPECT_EQ(grid[i].values, (std::vector<double>{expected[i][0], expected[i][1]}));
  }
  planner::SimulationOptions sim;
  sim.record_samples = false;
  const Scenario s = doc.Build();
  const RunResult paper = planner::Simulate(s, sim);
  EXPECT_EQ(grid[0].capture_time, paper.capture_time);
  EXPECT_EQ(grid[0].objective, CaptureObjective(paper, s));
  EXPECT_EQ(grid[0].peak_contact_force, paper.peak_contact_force);
  EXPECT_EQ(grid[0].captured, 1);
}

TEST(TuningFiles, NameKeysAndMetricsAsTheOtherFilesAndWriteBooleansAndMissingValues) {
  const std::vector<ParameterRange> params = {DefaultRange("theta_h"), DefaultRange("k_h")};
  TuningEvaluation captured;
  captured.values = {40, 10};
  captured.objective = captured.capture_time = 45.0;
  captured.captured = 1;
  captured.outcome = "CAPTURED";
  TuningEvaluation missed = captured;
  missed.index = 1;
  missed.capture_time = NAN;
  missed.captured = 0;
  missed.objective = 130;
  missed.outcome = "TIMEOUT";
  missed.stopped = 1;  // a shortened run
  missed.run_limit = 70;
  const std::string csv = TuningHistoryCsv({captured, missed}, params);
  std::istringstream in(csv);
  std::string header, row0, row1;
  std::getline(in, header);
  std::getline(in, row0);
  std::getline(in, row1);
  EXPECT_EQ(header,
            "index,control.theta_h_deg,control.k_h,objective_s,capture_time_s,outcome,captured,"
            "captured_samples,samples,stopped_samples,run_limit_s,peak_contact_force_N,"
            "peak_joint_torque_Nm,peak_base_attitude_deg,elapsed_s");
  for (const char* m : {planner::metric::kCaptureTime, planner::metric::kPeakContactForce,
                        planner::metric::kPeakJointTorque, planner::metric::kPeakBaseAttitude})
    EXPECT_NO_THROW(planner::FindMetric(m));  // the run metrics' own names
  EXPECT_EQ(row0, "0,40,10,45,45,CAPTURED,true,1,1,0,,0,0,0,0");  // run_limit_s unset
  EXPECT_EQ(row1, "1,40,10,130,,TIMEOUT,false,0,1,1,70,0,0,0,0");  // t_c missing: empty
  const nlohmann::json j = TuningEvaluationJson(missed, params);
  EXPECT_TRUE(j["captured"].is_boolean());
  EXPECT_FALSE(j["captured"].get<bool>());
  EXPECT_TRUE(j["capture_time_s"].is_null());
  EXPECT_EQ(j["parameters"]["control.theta_h_deg"], 40.0);
  EXPECT_TRUE(TuningEvaluationJson(captured, params)["captured"].get<bool>());
}

TEST(TuningFiles, PrintTheRunMetricsAsSummaryJsonDoesToTheLastDigit) {
  // tune.json and history.csv convert an evaluation's peaks to file units as the run metrics
  // table does for summary.json and runs.csv, so one run reads the same in every file: over
  // a sweep of angles, where x * 180 / pi and x * (180 / pi) differ for some.
  const std::vector<ParameterRange> params = {DefaultRange("k_h")};
  const planner::Metric& attitude = planner::FindMetric(planner::metric::kPeakBaseAttitude);
  const planner::Metric& force = planner::FindMetric(planner::metric::kPeakContactForce);
  for (int k = 1; k <= 200; ++k) {
    RunResult run;
    run.peak_base_attitude = 0.00123 * k;
    run.peak_contact_force = 0.37 * k;
    TuningEvaluation e;
    e.values = {10};
    e.peak_base_attitude = run.peak_base_attitude;
    e.peak_contact_force = run.peak_contact_force;
    const nlohmann::json j = TuningEvaluationJson(e, params);
    EXPECT_EQ(j[planner::metric::kPeakBaseAttitude].get<double>(), attitude.get(run)) << k;
    EXPECT_EQ(j[planner::metric::kPeakContactForce].get<double>(), force.get(run)) << k;
  }
}

}  // namespace
}  // namespace recap::tuning

namespace recap::tuning {
namespace {

TEST(TuningRanges, ComeFromTheSchemaAndBoundsGiveTheRest) {
  // control.theta_h_deg has a tuning range in the schema; target.mass has none.
  std::vector<ParameterRange> r = RangesOf({"control.theta_h_deg", "target.mass"});
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].key, "control.theta_h_deg");
  EXPECT_EQ(r[0].lower, DefaultRange("theta_h").lower);
  EXPECT_EQ(r[0].upper, DefaultRange("theta_h").upper);
  ASSERT_NE(FirstWithoutBounds(r), nullptr);
  EXPECT_EQ(FirstWithoutBounds(r)->key, "target.mass");
  EXPECT_FALSE(SetBounds(r, "control.k_h", 1.0, 2.0));  // not tuned here
  EXPECT_TRUE(SetBounds(r, "target.mass", 40.0, 60.0));
  EXPECT_EQ(FirstWithoutBounds(r), nullptr);
  EXPECT_EQ(r[1].lower, 40.0);
  EXPECT_EQ(r[1].upper, 60.0);
  EXPECT_TRUE(SetBounds(r, "control.theta_h_deg", 10.0, 20.0));  // a schema range overridden
  EXPECT_EQ(r[0].lower, 10.0);
}

}  // namespace
}  // namespace recap::tuning
