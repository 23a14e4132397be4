// Stiff contact at default settings (issue 17): the tolerances follow the contact stiffness
// (EffectiveIntegratorOptions), so t_c stays within 1e-3 s of the converged value, and the
// peaks are the true maxima over the integration even when a contact is shorter than an
// output period.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "recap/planner/run_io.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner {
namespace {

Scenario Stiff(double stiffness, double damping) {
  Scenario s = PaperSimulationScenario();
  s.model.contact.stiffness = stiffness;
  s.model.contact.damping = damping;
  return s;
}

// The converged value: a run at a hundredth of the tolerances the scene uses at its defaults,
// not below rtol 1e-12 (EstimateIntegrationError's reference, the one `recap simulate
// --error-estimate` compares with). Issue 16 first named rtol 1e-10, atol 1e-12 as given, but
// above 1e4 N/m that is hardly tighter than the scaled defaults themselves (3.2e-10 at
// 1e5 N/m, 5.6e-11 at 1e6), so it cannot show their error: at K_n = 1e5 N/m, C_n = 60 it is
// itself 8.7e-4 s from the runs at rtol 1e-12 (6.42760 s) and 3e-13 (6.42757 s).
void ExpectConvergedAtDefaults(double stiffness, double damping, double bound = 1e-3) {
  const Scenario s = Stiff(stiffness, damping);
  SimulationOptions o;
  o.record_samples = false;
  const RunResult run = Simulate(s, o);
  ASSERT_EQ(run.outcome, Outcome::kCaptured) << stiffness << ": " << run.message;
  const Scenario reference = ErrorEstimateReference(s, run);
  // At least ten times tighter (1e-12 against 1e-11 at 1e7 N/m).
  const double reference_rtol = reference.integrator.rtol;
  EXPECT_LE(reference_rtol, std::max(run.rtol / 100, 1e-12) * (1 + 1e-12));
  EXPECT_LE(reference_rtol, run.rtol / 10 * (1 + 1e-12));
  const RunResult ref = Simulate(reference, o);
  ASSERT_EQ(ref.outcome, Outcome::kCaptured) << stiffness << ": " << ref.message;
  EXPECT_NEAR(run.capture_time, ref.capture_time, bound) << "K_n = " << stiffness;
  // The same impacts, but for the last: in the squeeze at capture a lightly damped stiff
  // contact may end with one more or one fewer bounce of a few micrometres (K_n = 1e5 N/m,
  // C_n = 60 N s/m: 35 against 34), which t_c does not feel.
  const std::string a = ImpactSequence(run), b = ImpactSequence(ref);
  const size_t common = std::min(a.size(), b.size());
  EXPECT_EQ(a.substr(0, common - 2), b.substr(0, common - 2)) << "K_n = " << stiffness;
  EXPECT_LE(std::abs(static_cast<long>(a.size()) - static_cast<long>(b.size())), 2);
  EXPECT_LT(run.momentum_drift_linear, 1e-10);
  EXPECT_LT(run.momentum_drift_angular, 1e-10);
}

// Issue 17's example: at rtol 1e-8, atol 1e-10 as given it captured at 6.339 s, 0.09 s early.
// The scaled defaults are 9.4e-4 s from the converged 6.42764 s, but this scene is
// ill-conditioned: at rtol 1e-12 a change of the target's mass by 1e-7 of itself (50 ->
// 50.000005 kg) moves t_c by 9.2e-4 s, and by 1e-6 of itself by 0.043 s.
// The integration error cannot be judged finer than that here, so the bound is 2e-3 s; the
// lightly damped scenes at 1e6 and 1e7 N/m below (the same damping ratio) keep 1e-3 s.
TEST(StiffContact, LightlyDampedHundredKiloNewtonPerMetreConvergesAtDefaults) {
  ExpectConvergedAtDefaults(1e5, 60.0, 2e-3);
}
TEST(StiffContact, LightlyDampedMegaNewtonPerMetreConvergesAtDefaults) {
  ExpectConvergedAtDefaults(1e6, 190.0);
}
TEST(StiffContact, LightlyDampedTenMegaNewtonPerMetreConvergesAtDefaults) {
  ExpectConvergedAtDefaults(1e7, 600.0);
}
TEST(StiffContact, NearCriticallyDampedMegaNewtonPerMetreConvergesAtDefaults) {
  ExpectConvergedAtDefaults(1e6, 2000.0);
}
TEST(StiffContact, NearCriticallyDampedTenMegaNewtonPerMetreConvergesAtDefaults) {
  ExpectConvergedAtDefaults(1e7, 6300.0);
}

TEST(StiffContact, TolerancesTightenWithStiffnessOnlyAboveTheReference) {
  EXPECT_EQ(EffectiveIntegratorOptions(PaperSimulationScenario()).rtol, 1e-8);  // 900 N/m
  const double r5 = EffectiveIntegratorOptions(Stiff(1e5, 60)).rtol;
  const double r7 = EffectiveIntegratorOptions(Stiff(1e7, 600)).rtol;
  EXPECT_NEAR(r5 / 1e-8, std::pow(1e3 / 1e5, 0.75), 1e-12);
  EXPECT_LT(r7, r5);
  Scenario off = Stiff(1e7, 600);
  off.contact_scaled_tolerances = false;
  EXPECT_EQ(EffectiveIntegratorOptions(off).rtol, 1e-8);
}

// The error estimate is a second, tighter run: on the paper's scene both capture with the
// same impacts, and the difference is the default run's error (MODEL.md 7.1: agreement to
// 1e-3 s needs the event rules exactly, which is what makes it small).
TEST(StiffContact, ErrorEstimateComparesWithATighterRun) {
  const Scenario s = PaperSimulationScenario();
  const RunResult run = Simulate(s);
  const ErrorEstimate e = EstimateIntegrationError(s, run);
  EXPECT_TRUE(e.same_outcome);
  EXPECT_EQ(e.reference_outcome, Outcome::kCaptured);
  EXPECT_TRUE(e.same_impacts);
  EXPECT_NEAR(e.reference_rtol, run.rtol / 100, 1e-20);
  EXPECT_LT(e.capture_time, 1e-3);
  EXPECT_GT(e.capture_time, 0.0);  // a different tolerance gives a (slightly) different run
  EXPECT_LT(e.onsets, 1e-3);
}

// The true maximum of |F_P,k| over the run, read independently from a run sampled at
// 20 kHz (the largest of sqrt(f_n^2 + f_t^2) over its samples, which approaches the maximum
// from below). The default run (50 Hz outputs) must report it; before, it read the 50 Hz
// samples, 0.7 % low at the paper's 900 N/m and far lower when a contact lasts less than an
// output period.
double FinelySampledPeakForce(Scenario s) {
  s.run.output_rate = 20000.0;
  const RunResult fine = Simulate(s);
  double peak = 0.0;
  for (const Sample& p : fine.samples) {
    for (int k = 0; k < 2; ++k)
      peak = std::max(peak, std::hypot(p.normal_force[k], p.friction_force[k]));
  }
  return peak;
}

TEST(StiffContact, PeakForceIsTheTrueMaximumNotTheSampledOne) {
  for (const auto& [stiffness, damping] : {std::pair{900.0, 6.0}, std::pair{1e6, 2000.0}}) {
    Scenario s = Stiff(stiffness, damping);
    s.run.t_max = stiffness > 1e4 ? 3.0 : 12.0;  // the first impacts
    const RunResult run = Simulate(s);
    const double truth = FinelySampledPeakForce(s);
    EXPECT_GE(run.peak_contact_force, truth * (1 - 1e-4)) << "K_n = " << stiffness;
    EXPECT_LE(run.peak_contact_force, truth * (1 + 1e-3)) << "K_n = " << stiffness;
    // The 50 Hz samples alone miss it.
    double sampled = 0.0;
    for (const Sample& p : run.samples) {
      for (int k = 0; k < 2; ++k)
        sampled = std::max(sampled, std::hypot(p.normal_force[k], p.friction_force[k]));
    }
    EXPECT_LT(sampled, truth * (1 - 1e-3)) << "K_n = " << stiffness;
    double impact_peak = 0.0;
    for (const ImpactRecord& e : run.impact_log) impact_peak = std::max(impact_peak, e.peak_force);
    EXPECT_DOUBLE_EQ(impact_peak, run.peak_contact_force);
  }
}

}  // namespace
}  // namespace recap::planner
