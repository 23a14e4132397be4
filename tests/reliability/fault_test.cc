// Numerical faults are results, not crashes (docs/reliability.md): a run that cannot go on
// ends as FAULT with its reason in summary.json and exit status 0, and a study or a tuning run
// records a faulted sample and carries on with the others.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "recap_process.h"

namespace recap::reliability {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::IsEmpty;

// The first "outcome" and "message" found anywhere in a summary.
const nlohmann::json* Find(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  if (j.contains(key)) return &j.at(key);
  for (const auto& [k, v] : j.items()) {
    if (const nlohmann::json* found = Find(v, key)) return found;
  }
  return nullptr;
}

TEST(NumericalFault, StiffContactWithFewStepsEndsAsFaultWithItsReason) {
  const auto dir = FreshDirectory("fault/stiff");
  // K_n = 1e12 N/m makes the contact ~1e5 times stiffer than the paper's; cvode cannot cross
  // the first impact in 50 steps per output interval.
  const Outcome run = RunRecap({"simulate", RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml",
                                "--set", "contact.stiffness=1e12", "--set",
                                "integrator.max_steps=50", "--out", "r", "--quiet"},
                               dir);
  ASSERT_EQ(run.status, 0) << run.err;
  const auto summary = nlohmann::json::parse(ReadFile(dir / "r/summary.json"));
  const nlohmann::json* outcome = Find(summary, "outcome");
  const nlohmann::json* message = Find(summary, "message");
  ASSERT_NE(outcome, nullptr);
  ASSERT_NE(message, nullptr);
  EXPECT_EQ(*outcome, "FAULT");
  EXPECT_THAT(message->get<std::string>(), Not(IsEmpty()));
}

TEST(NumericalFault, StudyRecordsAFaultedSampleAndGoesOn) {
  const auto dir = FreshDirectory("fault/study");
  WriteFile(dir / "s.toml",
            ReadFile(RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml") +
                "\n[integrator]\nmax_steps = 50\n");
  // Half the samples have the paper's stiffness, half one the integrator cannot cross.
  WriteFile(dir / "x.study.toml",
            "[study]\nscenario = \"s.toml\"\nsamples = 4\nseed = 3\n[distributions]\n"
            "\"contact.stiffness\" = { dist = \"choice\", values = [900.0, 1e12] }\n");
  const Outcome run = RunRecap({"montecarlo", "x.study.toml", "--out", "mc", "--threads", "1",
                                "--quiet"},
                               dir);
  ASSERT_EQ(run.status, 0) << run.err;
  std::string all;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir / "mc")) {
    if (entry.is_regular_file()) all += ReadFile(entry.path());
  }
  EXPECT_THAT(all, HasSubstr("FAULT"));
  EXPECT_THAT(all, HasSubstr("CAPTURED"));
}

TEST(NumericalFault, TuningRecordsFaultedEvaluationsAndFinishes) {
  const auto dir = FreshDirectory("fault/tune");
  // Every evaluation faults: tuning still ends normally and says so in its history.
  const Outcome run = RunRecap({"tune", RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml",
                                "--set", "contact.stiffness=1e12", "--set",
                                "integrator.max_steps=50", "--max-evals", "4", "--threads", "1",
                                "--out", "t", "--quiet"},
                               dir);
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_THAT(ReadFile(dir / "t/history.csv"), HasSubstr("FAULT"));
  EXPECT_TRUE(nlohmann::json::accept(ReadFile(dir / "t/tune.json")));
}

}  // namespace
}  // namespace recap::reliability
