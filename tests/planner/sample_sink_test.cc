// What a run keeps is its caller's choice (SimulationOptions): the time series in the result,
// each sample handed to a sink, or the metrics only, and the choice changes no number.
#include <gtest/gtest.h>

#include <vector>

#include "recap/common/units.h"
#include "recap/planner/scenario.h"
#include "recap/planner/simulator.h"

namespace recap::planner {
namespace {

struct CollectingSink final : SampleSink {
  std::vector<Sample> samples;
  void Take(const Sample& s) override { samples.push_back(s); }
};

TEST(SampleSink, SeesExactlyTheSamplesARecordingRunKeepsAndChangesNoMetric) {
  Scenario s = PaperSimulationScenario();
  s.run.t_max = 5.0;  // free flight, two impacts and their events
  const RunResult recorded = Simulate(s);
  ASSERT_GT(recorded.samples.size(), 200u);

  CollectingSink sink;
  SimulationOptions o;
  o.record_samples = false;
  o.sample_sink = &sink;
  const RunResult sunk = Simulate(s, o);
  EXPECT_TRUE(sunk.samples.empty());
  ASSERT_EQ(sink.samples.size(), recorded.samples.size());
  for (size_t k = 0; k < sink.samples.size(); ++k) {
    const Sample& a = sink.samples[k];
    const Sample& b = recorded.samples[k];
    ASSERT_EQ(a.t, b.t) << k;
    EXPECT_EQ(a.at_event, b.at_event) << k;
    EXPECT_EQ(a.base, b.base) << k;
    EXPECT_EQ(a.target, b.target) << k;
    EXPECT_EQ(a.total_momentum, b.total_momentum) << k;
    EXPECT_EQ(a.energy_dissipated, b.energy_dissipated) << k;
    EXPECT_EQ(a.torques, b.torques) << k;
  }

  // Metrics only: the same run to the last bit.
  SimulationOptions metrics_only;
  metrics_only.record_samples = false;
  const RunResult bare = Simulate(s, metrics_only);
  for (const RunResult* r : {&sunk, &bare}) {
    EXPECT_EQ(r->outcome, recorded.outcome);
    EXPECT_EQ(r->end_time, recorded.end_time);
    EXPECT_EQ(r->peak_contact_force, recorded.peak_contact_force);
    EXPECT_EQ(r->peak_joint_torque, recorded.peak_joint_torque);
    EXPECT_EQ(r->energy_dissipated, recorded.energy_dissipated);
    EXPECT_EQ(r->momentum_drift_linear, recorded.momentum_drift_linear);
    EXPECT_EQ(r->stats.steps, recorded.stats.steps);
    EXPECT_EQ(r->impact_log.size(), recorded.impact_log.size());
  }
}

// With a 45 kg target, paper-simulation crosses two capture thresholds at 34.2324 and
// 34.2392 s, within one CVODE step that also holds the output time 34.24 s. The time series
// stays in time order and both crossings are samples, with the stiff and the explicit
// integrator (the second crossing used to come after the 34.24 s row with CVODE, and not at
// all with ARKODE: IntegratorTest.EventsAndOutputTimesComeInTimeOrder...).
TEST(SampleSink, TimeSeriesIsInTimeOrderWhereEventsCrowdAnOutputTime) {
  for (const auto kind : {integrators::IntegratorKind::kCvodeBdf,
                          integrators::IntegratorKind::kArkodeErk}) {
    SCOPED_TRACE(kind == integrators::IntegratorKind::kCvodeBdf ? "cvode" : "arkode-erk");
    Scenario s = PaperSimulationScenario();
    s.model.target.mass = 45.0;
    s.run.t_max = 34.5;
    s.integrator.kind = kind;
    const RunResult r = Simulate(s);
    ASSERT_GT(r.samples.size(), 1700u);
    int events_in_window = 0;
    for (size_t k = 1; k < r.samples.size(); ++k) {
      ASSERT_LE(r.samples[k - 1].t, r.samples[k].t) << "sample " << k;
      if (r.samples[k].at_event && r.samples[k].t > 34.23 && r.samples[k].t < 34.24)
        ++events_in_window;
    }
    EXPECT_EQ(events_in_window, 2);
  }
}

}  // namespace
}  // namespace recap::planner
