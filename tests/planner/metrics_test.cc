// The metrics table (metrics.h): summary.json's metrics are its names and values, counts are
// integers, a metric that is not defined is null, the impact sequences are arrays, and
// docs/simulation.md lists every metric.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "recap/planner/metrics.h"
#include "recap/planner/run_io.h"

namespace recap::planner {
namespace {

RunResult TimedOutRun() {
  RunResult r;
  r.outcome = Outcome::kTimeout;
  r.end_time = 120.0;
  r.impacts = {2, 1};
  r.peak_base_attitude = 0.5;  // rad
  r.final_target_spin = -0.1;  // rad/s
  ImpactRecord a, b, graze;
  a.arm = 1;
  a.controller_onset = 1.0;
  b.arm = 0;
  b.controller_onset = 2.0;
  graze.arm = 0;  // never seen by the controller
  r.impact_log = {a, graze, b};
  return r;
}

TEST(Metrics, NameSummaryJsonWithIntegerCountsNullForMissingAndArraySequences) {
  const RunResult r = TimedOutRun();
  const nlohmann::json j = MetricsJson(r);
  const std::vector<double> values = MetricValues(r);
  ASSERT_EQ(values.size(), RunMetrics().size());
  for (size_t i = 0; i < RunMetrics().size(); ++i) {
    const Metric& m = RunMetrics()[i];
    ASSERT_TRUE(j.contains(m.name)) << m.name;
    if (m.integer) {
      EXPECT_TRUE(j[m.name].is_number_integer()) << m.name;
      EXPECT_EQ(j[m.name].get<double>(), values[i]) << m.name;
    } else if (std::isfinite(values[i])) {
      EXPECT_EQ(j[m.name].get<double>(), values[i]) << m.name;
    } else {
      EXPECT_TRUE(j[m.name].is_null()) << m.name;  // t_c of a TIMEOUT, σ_min never computed
    }
  }
  EXPECT_TRUE(j[metric::kCaptureTime].is_null());
  EXPECT_EQ(j[metric::kImpactsArm1].get<int>(), 2);
  EXPECT_EQ(j[metric::kPhysicalImpacts].get<int>(), 3);
  EXPECT_DOUBLE_EQ(j[metric::kPeakBaseAttitude].get<double>(), 0.5 * 180 / M_PI);  // degrees
  EXPECT_DOUBLE_EQ(j[metric::kFinalTargetSpin].get<double>(), -0.1 * 180 / M_PI);
  EXPECT_EQ(j["impact_sequence"], nlohmann::json::parse("[2, 1]"));
  EXPECT_EQ(j["contact_sequence"], nlohmann::json::parse("[2, 1, 1]"));
  EXPECT_EQ(ImpactSequence(r), "2,1");
  EXPECT_THROW(FindMetric("capture_time"), std::invalid_argument);  // units are in the names
}

TEST(Metrics, EventsCsvWritesAMissingValueAsAnEmptyCell) {
  const RunResult r = TimedOutRun();
  std::istringstream csv(EventsCsv(r));
  std::string header, graze;
  std::getline(csv, header);
  std::getline(csv, graze);
  std::getline(csv, graze);  // the second contact, never seen: no controller onset
  EXPECT_EQ(graze.find("nan"), std::string::npos) << graze;
  EXPECT_NE(graze.find(",false,0,,"), std::string::npos) << graze;
}

TEST(Metrics, AreAllListedInTheSimulationDocs) {
  std::ifstream in(std::string(RECAP_SOURCE_DIR) + "/docs/simulation.md");
  std::stringstream text;
  text << in.rdbuf();
  for (const Metric& m : RunMetrics())
    EXPECT_NE(text.str().find("`" + m.name + "`"), std::string::npos) << m.name;
}

}  // namespace
}  // namespace recap::planner
