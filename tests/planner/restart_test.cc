// The integrator restarts (BDF back to order 1) only where the right-hand side jumps: at a
// contact onset or release and at the controller's phase changes, not at the capture
// thresholds, which only start or stop the dwell clock (docs/model-notes.md).
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner {
namespace {

// The distinct times at which a contact or the controller's view of one switched.
std::set<double> ContactSwitchTimes(const RunResult& r) {
  std::set<double> times;
  for (const ImpactRecord& e : r.impact_log) {
    times.insert(e.onset);
    if (std::isfinite(e.controller_onset)) times.insert(e.controller_onset);
    if (std::isfinite(e.release)) times.insert(e.release);
  }
  return times;
}

TEST(IntegratorRestarts, HappenAtContactSwitchesOnlyNotAtCaptureThresholds) {
  const RunResult r = Simulate(PaperSimulationScenario());
  ASSERT_EQ(r.outcome, Outcome::kCaptured) << r.message;
  const std::set<double> switches = ContactSwitchTimes(r);
  // Continuous control: no control samples, so every restart is a contact switch, and
  // every contact switch is one restart (a release of the force law and of the controller's
  // contact at the same instant is one).
  EXPECT_EQ(r.stats.restarts, static_cast<long>(switches.size()));
  // The capture thresholds were crossed (the dwell that ends in capture starts at one)
  // without a restart: t_c is not a contact switch here.
  EXPECT_EQ(switches.count(r.capture_time), 0u);
}

TEST(IntegratorRestarts, HappenAtContactSwitchesOnlyWithAStiffContact) {
  // At 1e5 N/m the impacts are short and many; the restarts are still exactly the contact
  // switches (a whole 1e5 N/m run used to restart 325 times for its 141 switches).
  Scenario s = PaperSimulationScenario();
  s.model.contact.stiffness = 1e5;
  s.model.contact.damping = 60.0;
  s.run.t_max = 10.0;
  const RunResult r = Simulate(s);
  ASSERT_NE(r.outcome, Outcome::kFault) << r.message;
  EXPECT_EQ(r.stats.restarts, static_cast<long>(ContactSwitchTimes(r).size()));
}

}  // namespace
}  // namespace recap::planner
