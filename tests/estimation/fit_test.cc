// Fits to logs of the paper's simulation, whose truth is known (MODEL.md 7.1): m_t = 50 kg,
// I_t = 3.0625 kg m^2, mu = 0.1 (and K_n = 900 N/m, C_n = 6 N s/m).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "paper_logs.h"
#include "recap/estimation/estimate_io.h"
#include "recap/estimation/estimator.h"

namespace recap::estimation {
namespace {

using testing::kDeg;
using testing::PaperLog;

constexpr double kTruth[] = {50.0, 3.0625, 0.1};

void Print(const char* what, const EstimationResult& r) {
  std::cout << what << ": " << r.windows.size() << " windows, " << r.residuals.size()
            << " poses, " << r.iterations << " iterations, " << r.wall_time << " s, sigma "
            << r.sigma_position << " m " << r.sigma_angle << " rad (" << r.sigma_source
            << "), reduced chi2 " << r.reduced_chi2 << "\n"
            << EstimateMarkdown(r);
  for (const auto& n : r.notes) std::cout << "note: " << n << "\n";
}

ObservationLog NoisyLog() { return PaperLog(1e-3, 0.5 * kDeg, 2026); }

// One start, no profile: for the tests of other things, a fifth of the default's work.
EstimationOptions Quick() {
  EstimationOptions o;
  o.starts = 1;
  o.profile = false;
  return o;
}

const EstimationResult& NoisyFit() {
  static const EstimationResult r = [] {
    EstimationResult fit = Estimate(NoisyLog(), EstimationOptions{});
    Print("1 mm, 0.5 deg", fit);
    return fit;
  }();
  return r;
}

TEST(Estimate, NoiseFreeLogRecoversMassInertiaAndFrictionWithinHalfAPercent) {
  ASSERT_EQ(testing::PaperRun().outcome, planner::Outcome::kCaptured);
  const EstimationResult r = Estimate(PaperLog(), Quick());
  Print("noise-free", r);
  ASSERT_EQ(r.parameters.size(), 3u);
  EXPECT_TRUE(r.converged) << r.solver_report;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(r.parameters[i].identifiable) << r.parameters[i].reason;
    EXPECT_NEAR(r.parameters[i].value, kTruth[i], 0.005 * kTruth[i]) << i;
  }
}

// 1 mm and 0.5 deg at 100 Hz: the whole log is fitted as one continuous trajectory, so the
// free flight between impacts (up to 11 s) pins each impact's velocity change down; the sds
// come out near 0.5 % (m_t) and 3 % (I_t, mu). Seed 2026: -0.4 %, -5.2 %, -5.2 %.
TEST(Estimate, NoisyLogRecoversEachParameterWithinThreeSdAndTenPercent) {
  const EstimationResult& r = NoisyFit();
  ASSERT_EQ(r.parameters.size(), 3u);
  EXPECT_EQ(r.sigma_source, "sidecar");
  // The weights are the true sigmas, so the residuals should be noise: chi2/dof near 1.
  EXPECT_NEAR(r.reduced_chi2, 1.0, 0.05);
  for (int i = 0; i < 3; ++i) {
    const ParameterEstimate& p = r.parameters[i];
    ASSERT_TRUE(p.identifiable) << p.reason;
    EXPECT_GT(p.sd, 0.0);
    EXPECT_LT(std::abs(p.value - kTruth[i]), 3 * p.sd) << i;
    EXPECT_LT(std::abs(p.value - kTruth[i]), 0.1 * kTruth[i]) << i;
  }
}

// Over independent noise seeds the errors must scatter as the reported sds say: each
// within 3 sd and 10 %, and the mean squared error in sd units, a chi-square(8) / 8 when
// the sds are right, inside its two-sided 99.5 % range [0.14, 2.7] for every parameter (too
// small: the sds are inflated; too large: overconfident, or a bias).
TEST(Estimate, ErrorsOverNoiseSeedsScatterAsTheReportedSds) {
  constexpr int kSeeds = 8;
  Eigen::Vector3d mean_z2 = Eigen::Vector3d::Zero();
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const EstimationResult r = Estimate(PaperLog(1e-3, 0.5 * kDeg, seed), Quick());
    ASSERT_TRUE(r.converged) << "seed " << seed << ": " << r.solver_report;
    std::cout << "seed " << seed << ":";
    for (int i = 0; i < 3; ++i) {
      const ParameterEstimate& p = r.parameters[i];
      ASSERT_TRUE(p.identifiable) << "seed " << seed << ": " << p.reason;
      const double z = (p.value - kTruth[i]) / p.sd;
      std::cout << " " << ParameterName(p.parameter) << " "
                << 100 * (p.value / kTruth[i] - 1) << " % (" << z << " sd)";
      EXPECT_LT(std::abs(z), 3.0) << "seed " << seed << " " << ParameterName(p.parameter);
      EXPECT_LT(std::abs(p.value - kTruth[i]), 0.1 * kTruth[i])
          << "seed " << seed << " " << ParameterName(p.parameter);
      mean_z2(i) += z * z / kSeeds;
    }
    std::cout << "\n";
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(mean_z2(i), 0.14) << i;
    EXPECT_LT(mean_z2(i), 2.7) << i;
  }
}

// The windows are one trajectory: at the solution each linked window ends where the next
// begins, far below the noise (the defect is weighted 1000x a pose residual).
TEST(Estimate, LinkedWindowsJoinIntoOneContinuousTrajectory) {
  const EstimationResult& r = NoisyFit();
  ASSERT_GE(r.windows.size(), 10u);
  for (size_t w = 0; w + 1 < r.windows.size(); ++w) {
    ASSERT_TRUE(r.windows[w].linked) << w;
    EXPECT_LT(r.windows[w].defect, 0.01) << "window " << w << " (sigma units)";
  }
  EXPECT_FALSE(r.windows.back().linked);
}

TEST(Estimate, RobustLossIgnoresGrossMotionCaptureOutliers) {
  // Six frames in mid-contact (the first six impacts) replaced by gross errors (5 cm,
  // 10 deg: 50 and 20 sigma), as a motion-capture system produces when it swaps markers.
  ObservationLog log = NoisyLog();
  const EstimationResult& clean = NoisyFit();
  const auto& impacts = testing::PaperRun().impact_log;
  ASSERT_GE(impacts.size(), 6u);
  for (int k = 0; k < 6; ++k) {
    const double t = 0.5 * (impacts[k].onset + impacts[k].release);
    const size_t i = static_cast<size_t>(std::lround(t * 100.0));
    log.samples[i].target += Eigen::Vector3d(k % 2 ? 0.05 : -0.05, 0.03, 10 * kDeg);
  }
  const EstimationResult robust = Estimate(log, Quick());
  Print("outliers, huber", robust);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(robust.parameters[i].identifiable);
    EXPECT_LT(std::abs(robust.parameters[i].value - clean.parameters[i].value),
              clean.parameters[i].sd)
        << i;
  }
}

TEST(Estimate, MassInertiaStiffnessAndDampingTogetherAreNamedAsNotIdentifiable) {
  // Scaling m_t, I_t, K_n and C_n by one factor leaves every acceleration unchanged: the
  // log fixes only their ratios, and the estimator must say so instead of a number.
  EstimationOptions o = Quick();
  o.estimate = ParseParameterList("mass,inertia,friction,stiffness,damping");
  o.initial.mass = 40;
  const EstimationResult r = Estimate(PaperLog(1e-3, 0.5 * kDeg, 7), o);
  Print("all five", r);
  ASSERT_EQ(r.parameters.size(), 5u);
  for (Parameter p : {Parameter::kMass, Parameter::kInertia, Parameter::kStiffness,
                      Parameter::kDamping}) {
    EXPECT_FALSE(r.parameters[static_cast<int>(p)].identifiable) << ParameterName(p);
    EXPECT_TRUE(std::isnan(r.parameters[static_cast<int>(p)].value));
  }
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes[0].find("mass, inertia, stiffness and damping"), std::string::npos)
      << r.notes[0];
  // Friction lies off that null direction: it keeps a value and an sd (pseudo-inverse).
  const ParameterEstimate& mu = r.parameters[static_cast<int>(Parameter::kFriction)];
  EXPECT_TRUE(mu.identifiable);
  EXPECT_GT(mu.sd, 0.0);
}

// The weights are the true sigmas, so at the solution each channel's residuals (sigma
// units, residuals.csv) should be unit-variance noise; the outliers of the robust test would
// stand out in them.
TEST(Estimate, NoisyFitResidualsAreUnitVarianceNoiseInEachChannel) {
  const EstimationResult& r = NoisyFit();
  int poses = 0;
  for (const ImpactWindow& w : r.windows) poses += w.samples;
  ASSERT_EQ(static_cast<int>(r.residuals.size()), poses);
  EXPECT_EQ(r.num_residuals, 3 * poses + 6 * (static_cast<int>(r.windows.size()) - 1));
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero(), sum = Eigen::Vector3d::Zero();
  for (const PoseResidual& p : r.residuals) {
    const Eigen::Vector3d v(p.x, p.y, p.theta);
    sum += v;
    sum_sq += v.cwiseProduct(v);
  }
  const double n = static_cast<double>(r.residuals.size());
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(sum(c) / n, 0.0, 0.1) << c;
    EXPECT_NEAR(std::sqrt(sum_sq(c) / n), 1.0, 0.1) << c;
  }
}

// The free flight around the impacts is what measures their velocity changes: keeping only
// 0.5 s of it each side (and so cutting the one trajectory into several) must leave larger
// sds than the whole log, and the two fits must agree within those sds. The starting mass
// comes from the impulse-momentum balance around each impact either way (a fixed 10 kg
// start slid into the light-target minimum, m_t about 2 kg, when padding merged the spans).
TEST(Estimate, LessFreeFlightAroundTheImpactsMeansLargerSds) {
  EstimationOptions o = Quick();
  o.window_padding = 0.5;
  const EstimationResult r = Estimate(NoisyLog(), o);
  Print("0.5 s padding", r);
  const EstimationResult& all = NoisyFit();
  EXPECT_NEAR(r.start.mass, kTruth[0], 0.2 * kTruth[0]);
  EXPECT_LT(r.residuals.size(), all.residuals.size());
  for (int i = 0; i < 3; ++i) {
    const ParameterEstimate& p = r.parameters[i];
    ASSERT_TRUE(p.identifiable) << p.reason;
    EXPECT_GT(p.sd, 1.5 * all.parameters[i].sd) << i;
    EXPECT_LT(std::abs(p.value - kTruth[i]), 3 * p.sd) << i;
    EXPECT_LT(std::abs(p.value - all.parameters[i].value), 3 * p.sd) << i;
  }
}

// The links are information: the same windows without them (each its own trajectory, as
// between the gaps of a finite padding) must give larger sds, since only the links carry the
// free flight of one window into the velocity change of the impact in the next, and still
// contain the truth.
TEST(Estimate, IndependentWindowsGiveLargerSdsThanTheLinkedTrajectory) {
  EstimationOptions o = Quick();
  o.link_windows = false;
  const EstimationResult r = Estimate(NoisyLog(), o);
  Print("independent windows", r);
  const EstimationResult& linked = NoisyFit();
  ASSERT_EQ(r.windows.size(), linked.windows.size());
  for (const ImpactWindow& w : r.windows) EXPECT_FALSE(w.linked);
  for (int i = 0; i < 3; ++i) {
    const ParameterEstimate& p = r.parameters[i];
    ASSERT_TRUE(p.identifiable) << p.reason;
    EXPECT_LT(std::abs(p.value - kTruth[i]), 3 * p.sd) << i;
    EXPECT_GT(p.sd, 2.0 * linked.parameters[i].sd) << i;  // seed 2026: 4.7x, 8.9x, 8.8x
  }
}

// Tracking dropouts: every 20th pose and a 0.3 s block in mid-contact missing (as the
// reader leaves a log whose rows had empty cells). The fit integrates across the gaps and
// agrees with the full log's within an sd, with sds no smaller (fewer poses, less
// information).
TEST(Estimate, ALogWithDropoutsFitsAsTheFullLogDoes) {
  ObservationLog log = NoisyLog();
  const auto& impacts = testing::PaperRun().impact_log;
  ASSERT_GE(impacts.size(), 3u);
  const double block = 0.5 * (impacts[2].onset + impacts[2].release);
  std::vector<ObservationSample> kept;
  for (size_t i = 0; i < log.samples.size(); ++i) {
    const double t = log.samples[i].t;
    if (i % 20 == 7 || (t > block - 0.15 && t < block + 0.15)) continue;
    kept.push_back(log.samples[i]);
  }
  const size_t full_size = log.samples.size();
  log.samples = kept;
  EXPECT_LT(log.samples.size(), full_size * 0.96);
  EstimationOptions o = Quick();
  const EstimationResult r = Estimate(log, o);
  const EstimationResult full = Estimate(NoisyLog(), o);
  ASSERT_EQ(r.outcome, Outcome::kEstimated);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(r.parameters[i].value - full.parameters[i].value),
              full.parameters[i].sd)
        << ParameterName(r.parameters[i].parameter);
    EXPECT_GT(r.parameters[i].sd, 0.99 * full.parameters[i].sd)
        << ParameterName(r.parameters[i].parameter);
  }
}

// Where Levenberg-Marquardt stops early is not an estimate, and its covariance is not an
// uncertainty: with one iteration per solve no start can converge, and no number is given;
// the outcome says "did not converge", not "not identifiable".
TEST(Estimate, AFitThatDoesNotConvergeReportsNoNumberAndSaysSo) {
  EstimationOptions o = Quick();
  o.max_iterations = 1;
  const EstimationResult r = Estimate(NoisyLog(), o);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.outcome, Outcome::kNotConverged);
  EXPECT_STREQ(OutcomeName(r.outcome), "not_converged");
  ASSERT_EQ(r.parameters.size(), 3u);
  for (const ParameterEstimate& p : r.parameters) {
    EXPECT_FALSE(p.converged) << ParameterName(p.parameter);
    EXPECT_TRUE(std::isnan(p.value));
    EXPECT_NE(p.reason.find("did not converge"), std::string::npos) << p.reason;
    EXPECT_EQ(p.reason.find("identifiable"), std::string::npos) << p.reason;
  }
  bool noted = false;
  for (const std::string& n : r.notes) noted |= n.find("--max-iterations") != std::string::npos;
  EXPECT_TRUE(noted);
  const nlohmann::json j = EstimateJson(r, NoisyLog(), o);
  EXPECT_EQ(j["outcome"], "not_converged");
  EXPECT_TRUE(j["parameters"]["mass"]["identifiable"].is_null());
}

// The profile-likelihood interval's ends are where the chi-square, minimized over
// everything else, has risen by 3.84 (chi-square(1), 95 %): refitting with the mass held at
// the upper end must find that rise. On this log the model is close to linear over the
// interval, so the profile and the covariance's +- 1.96 sd agree.
TEST(Estimate, ProfileIntervalEndsAreWhereTheChiSquareRisesBy3_84) {
  const EstimationResult& r = NoisyFit();
  for (const ParameterEstimate& p : r.parameters) {
    ASSERT_TRUE(std::isfinite(p.profile_lower) && std::isfinite(p.profile_upper))
        << ParameterName(p.parameter);
    EXPECT_LT(p.profile_lower, p.value);
    EXPECT_GT(p.profile_upper, p.value);
    EXPECT_TRUE(p.profile_agrees) << ParameterName(p.parameter);
    EXPECT_NEAR(p.profile_upper - p.value, 1.96 * p.sd, 0.25 * 1.96 * p.sd);
  }
  EstimationOptions held = Quick();
  held.estimate = ParseParameterList("inertia,friction");
  held.fixed.mass = r.parameters[0].profile_upper;
  held.initial.inertia = r.parameters[1].value;
  held.initial.friction = r.parameters[2].value;
  const EstimationResult at_bound = Estimate(NoisyLog(), held);
  ASSERT_TRUE(at_bound.converged);
  EXPECT_NEAR(2.0 * (at_bound.final_cost - r.final_cost), kProfileChi2, 0.3);
}

// Every start is fitted and reported; the answer is the lowest minimum found, and the
// minima are listed lowest first with their chi-square above it.
TEST(Estimate, EveryStartIsFittedAndTheAnswerIsTheLowestMinimum) {
  const EstimationResult& r = NoisyFit();
  ASSERT_GE(r.starts.size(), 5u);
  ASSERT_FALSE(r.minima.empty());
  EXPECT_EQ(r.minima[0].delta_chi2, 0.0);
  EXPECT_NEAR(r.minima[0].cost, r.final_cost, 1e-9 * r.final_cost);
  for (size_t m = 1; m < r.minima.size(); ++m) EXPECT_GT(r.minima[m].delta_chi2, 0.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(Get(r.minima[0].params, r.parameters[i].parameter), r.parameters[i].value);
  }
  int reached = 0;
  for (const StartRecord& s : r.starts) {
    if (s.minimum >= 0) {
      ++reached;
      EXPECT_GE(s.final_cost, r.final_cost * (1 - 1e-12));
    }
  }
  EXPECT_GE(r.minima[0].starts.size(), 2u) << "the default start and at least one other";
  EXPECT_GE(reached, 3);
}

// I_t and mu come out 0.999+ correlated: the spin changes fix mu / I_t. The result names the
// ratio and its sd, which is far below either parameter's.
TEST(Estimate, StronglyCorrelatedParametersNameTheRatioTheLogDetermines) {
  const EstimationResult& r = NoisyFit();
  ASSERT_EQ(r.combinations.size(), 1u);
  const DeterminedCombination& d = r.combinations[0];
  EXPECT_EQ(d.a, Parameter::kInertia);
  EXPECT_EQ(d.b, Parameter::kFriction);
  EXPECT_TRUE(d.ratio);
  EXPECT_GT(d.correlation, 0.99);
  EXPECT_NEAR(d.value, r.parameters[1].value / r.parameters[2].value, 1e-9 * d.value);
  EXPECT_LT(d.relative_sd, 0.2 * r.parameters[1].sd / r.parameters[1].value);
  EXPECT_NEAR(d.value, 3.0625 / 0.1, 3 * d.relative_sd * d.value + 1e-3 * d.value);
}

// The log of issue 19: a heavier target (65 kg, I_t 4.2, mu 0.08), noise seed 104. Tiled in
// 3 s windows, every start ends in a minimum where the model misses a light touch of arm 1
// (34.5-35.5 s, 0.2 mm deep) and m_t comes out 67.96 +- 0.32 (9.3 sd off), its chi-square
// 279 above the truth's. The residuals of the free flight before it are then not noise, and
// refits from other tilings find the minimum with the touch.
TEST(Estimate, AMissedLightTouchIsFoundAgainAndTheIntervalsHoldTheTruth) {
  planner::Scenario sc = testing::Paper100Hz();
  sc.model.target.mass = 65.0;
  sc.model.target.inertia = 4.2;
  sc.model.contact.friction = 0.08;
  const planner::RunResult run = planner::Simulate(sc);
  const ObservationLog log = testing::LogOf(sc, run, 1e-3, 0.5 * kDeg, 104);
  const EstimationResult r = Estimate(log, EstimationOptions{});
  Print("65 kg, seed 104", r);
  ASSERT_EQ(r.outcome, Outcome::kEstimated);
  const double truth[] = {65.0, 4.2, 0.08};
  for (int i = 0; i < 3; ++i) {
    const ParameterEstimate& p = r.parameters[i];
    EXPECT_LT(std::abs(p.value - truth[i]), 3 * p.sd) << ParameterName(p.parameter);
    EXPECT_LE(p.profile_lower, truth[i]) << ParameterName(p.parameter);
    EXPECT_GE(p.profile_upper, truth[i]) << ParameterName(p.parameter);
  }
  EXPECT_GT(r.starts.size(), 5u) << "the retilings ran";
  EXPECT_NE(r.max_window, 3.0);
  // The 3 s tiling's minimum is still listed, far above the answer.
  bool wrong_listed = false;
  for (const LocalMinimum& m : r.minima) {
    wrong_listed |= m.delta_chi2 > 100 && std::abs(m.params.mass - 67.96) < 0.2;
  }
  EXPECT_TRUE(wrong_listed);
}

}  // namespace
}  // namespace recap::estimation
