// The controller's event logic seen from a whole run (MODEL.md 5.1-5.2): the delta_on
// hysteresis, a graze the controller never sees, the chattering FAULT, and sampled control
// with delay and noise.
#include <gtest/gtest.h>

#include <cmath>

#include "recap/planner/run_io.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner {
namespace {

// The samples recorded at the event point t (events add samples to the time series).
const Sample* EventSampleAt(const RunResult& r, double t) {
  for (const Sample& p : r.samples)
    if (p.at_event && p.t == t) return &p;
  return nullptr;
}

// For the controller a contact begins when delta rises through delta_on and ends when it
// falls through 0; the force law switches at delta = 0 both ways. So every impact's
// controller onset comes after its force-law onset, with the penetration at delta_on then.
TEST(ControllerEvents, ControllerSeesAContactAtDeltaOnAndLosesItAtZero) {
  Scenario s = PaperSimulationScenario();
  s.control.delta_on = 1e-4;  // large enough to tell the two onsets apart clearly
  s.run.t_max = 20.0;
  const RunResult r = Simulate(s);
  ASSERT_GE(r.impact_log.size(), 2u);
  for (const ImpactRecord& e : r.impact_log) {
    ASSERT_TRUE(e.SeenByController());
    EXPECT_GT(e.controller_onset, e.onset);
    const Sample* on = EventSampleAt(r, e.controller_onset);
    ASSERT_NE(on, nullptr);
    EXPECT_NEAR(on->penetration[e.arm], s.control.delta_on, 1e-9);
    if (std::isfinite(e.release)) {
      const Sample* off = EventSampleAt(r, e.release);
      ASSERT_NE(off, nullptr);
      EXPECT_NEAR(off->penetration[e.arm], 0.0, 1e-9);
      EXPECT_NE(off->phase, Phase::kImpact);  // the controller left IMPACT at the release
    }
  }
}

// A contact whose penetration never reaches delta_on is a graze: the force law acts (the
// target is pushed), but the controller's phase does not change and it is no impact. With
// delta_on = 2 cm the first touch of paper-simulation (arm 2, about 1.2 cm deep: the tip, a
// stiff moving wall at 5 cm/s, against a 50 kg target on a 900 N/m spring) is such a graze:
// the controller keeps approaching until arm 1 touches deeply enough.
TEST(ControllerEvents, GrazeShallowerThanDeltaOnMovesTheTargetButNotThePhase) {
  Scenario s = PaperSimulationScenario();
  s.control.delta_on = 0.02;
  s.run.t_max = 4.0;
  const RunResult r = Simulate(s);
  ASSERT_GE(r.impact_log.size(), 2u);
  const ImpactRecord& graze = r.impact_log[0];
  const ImpactRecord& seen = r.impact_log[1];
  EXPECT_FALSE(graze.SeenByController());
  ASSERT_TRUE(seen.SeenByController());
  EXPECT_NE(seen.arm, graze.arm);
  bool pushed = false;
  for (const Sample& p : r.samples) {
    if (p.t < graze.onset || p.t >= seen.controller_onset) continue;
    EXPECT_EQ(p.phase, Phase::kApproach) << p.t;  // the graze changes no phase
    EXPECT_LT(p.penetration[graze.arm], s.control.delta_on);
    pushed = pushed || p.target_velocity.norm() > 1e-3;  // from rest
  }
  EXPECT_TRUE(pushed);
  EXPECT_EQ(r.impacts[graze.arm], 0);
  EXPECT_EQ(r.impacts[seen.arm], 1);
  EXPECT_EQ(ImpactSequence(r), std::to_string(seen.arm + 1));
  EXPECT_EQ(ContactSequence(r), std::to_string(graze.arm + 1) + "," + std::to_string(seen.arm + 1));
}

// More than capture.chatter_events contact events within capture.chatter_window end the run
// as FAULT: with a window of 1 s and at most 2 events, the first impact's force-law onset,
// controller onset and release (three events within 0.1 s) trip it.
TEST(ControllerEvents, TooManyContactEventsInTheWindowEndTheRunAsChatteringFault) {
  Scenario s = PaperSimulationScenario();
  s.capture.chatter_events = 2;
  s.capture.chatter_window = 1.0;
  const RunResult r = Simulate(s);
  EXPECT_EQ(r.outcome, Outcome::kFault);
  EXPECT_NE(r.message.find("chattering"), std::string::npos) << r.message;
  ASSERT_FALSE(r.impact_log.empty());
  EXPECT_LT(r.end_time, r.impact_log.front().onset + 1.0);
}

// Sampled control: the delay and the noise act only on what the controller measures. The
// physics (momentum) is untouched; the same seed gives the same run, another seed another
// run; a delay changes the run, and so does noise.
TEST(ControllerEvents, DelayAndNoiseChangeOnlyWhatTheControllerMeasures) {
  Scenario s = PaperSimulationScenario();
  s.sensing.rate_hz = 100.0;
  s.run.t_max = 30.0;
  SimulationOptions o;
  o.record_samples = false;
  const RunResult plain = Simulate(s, o);

  Scenario delayed = s;
  delayed.sensing.delay = 0.05;
  const RunResult d = Simulate(delayed, o);
  EXPECT_NE(EventsCsv(d), EventsCsv(plain));
  // Before the first contact the target is at rest and measured exactly, so the delay
  // changes nothing until then.
  ASSERT_FALSE(d.impact_log.empty());
  EXPECT_NEAR(d.impact_log.front().onset, plain.impact_log.front().onset, 1e-9);

  Scenario noisy = s;
  noisy.sensing.noise_position = 1e-3;
  noisy.sensing.noise_velocity = 1e-3;
  noisy.sensing.seed = 7;
  const RunResult n1 = Simulate(noisy, o);
  const RunResult n2 = Simulate(noisy, o);
  noisy.sensing.seed = 8;
  const RunResult n3 = Simulate(noisy, o);
  EXPECT_EQ(EventsCsv(n1), EventsCsv(n2));
  EXPECT_EQ(MetricsJson(n1).dump(), MetricsJson(n2).dump());
  EXPECT_NE(EventsCsv(n1), EventsCsv(n3));
  EXPECT_NE(EventsCsv(n1), EventsCsv(plain));
  for (const RunResult* r : {&plain, &d, &n1, &n3}) {
    EXPECT_LT(r->momentum_drift_linear, 1e-10);
    EXPECT_LT(r->momentum_drift_angular, 1e-10);
  }
}

}  // namespace
}  // namespace recap::planner
