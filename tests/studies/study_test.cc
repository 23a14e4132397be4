// Study files: what they accept, what they reject (and how the message says it), and the
// samples they draw: reproducible per index and distributed as the file says.
#include "recap/studies/study.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "recap/studies/runner.h"

namespace recap::studies {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

const std::string kScenarios = std::string(RECAP_SOURCE_DIR) + "/scenarios";

Study Load(const std::string& distributions, const std::string& head = "samples = 10\nseed = 7\n") {
  const std::string text = "[study]\nscenario = \"paper-simulation.toml\"\n" + head +
                           "\n[distributions]\n" + distributions;
  return Study::FromString(text, "test.study.toml", kScenarios);
}

// The message of the ParseError (planner::InputError) that loading throws ("" if none).
std::string LoadError(const std::string& distributions,
                      const std::string& head = "samples = 10\nseed = 7\n") {
  try {
    Load(distributions, head);
  } catch (const common::ParseError& e) {
    return e.what();
  }
  return "";
}

TEST(StudyFile, ReadsTheShippedPaperRobustnessStudy) {
  const Study study = Study::FromFile(kScenarios + "/paper-robustness.study.toml");
  EXPECT_EQ(study.samples(), 1000);
  EXPECT_EQ(study.seed(), 42u);
  // Sorted: the draw order and the runs.csv column order.
  EXPECT_EQ(study.keys(), (std::vector<std::string>{
                              "contact.damping", "contact.friction", "contact.stiffness",
                              "control.approach_speed", "target.mass", "target.offset",
                              "target.spin_deg_s"}));
}

TEST(StudyFile, RejectsAnUnknownScenarioKeyNamingFileLineAndKey) {
  const std::string error =
      LoadError("\"target.mas\" = { dist = \"uniform\", min = 1, max = 2 }\n");
  EXPECT_THAT(error, AllOf(HasSubstr("test.study.toml:7:"), HasSubstr("target.mas"),
                           HasSubstr("not a numeric scenario key")));
}

TEST(StudyFile, RejectsAStringKeyAndAnArrayWithoutIndex) {
  EXPECT_THAT(LoadError("\"contact.model\" = { dist = \"choice\", values = [1] }\n"),
              HasSubstr("not a numeric scenario key"));
  EXPECT_THAT(LoadError("\"chaser.links.mass\" = { dist = \"uniform\", min = 1, max = 2 }\n"),
              HasSubstr("chaser.links.mass[i]"));
  // An element is fine.
  EXPECT_EQ(LoadError("\"chaser.links.mass[2]\" = { dist = \"uniform\", min = 11, max = 13 }\n"),
            "");
}

TEST(StudyFile, RejectsAnUnknownDistributionListingTheAllowedOnes) {
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"gauss\", mean = 50, sd = 5 }\n"),
              AllOf(HasSubstr("test.study.toml:7:"), HasSubstr("unknown dist = \"gauss\""),
                    HasSubstr("\"truncated-normal\" (mean, sd, min, max)")));
}

TEST(StudyFile, RejectsBadParameters) {
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"normal\", mean = 50, sigma = 5 }\n"),
              HasSubstr("'sigma' is not a parameter of dist = \"normal\": it takes mean, sd"));
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"normal\", mean = 50 }\n"),
              HasSubstr("needs sd"));
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"uniform\", min = 60, max = 40 }\n"),
              HasSubstr("needs min <= max, got min = 60 and max = 40"));
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"normal\", mean = 50, sd = -1 }\n"),
              HasSubstr("sd = -1 must be >= 0"));
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"normal\", mean = \"50\", sd = 1 }\n"),
              HasSubstr("must be a finite number"));
  EXPECT_THAT(
      LoadError("\"target.mass\" = { dist = \"choice\", values = [40, 50], weights = [1] }\n"),
      HasSubstr("weights has 1 entries but values has 2"));
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"truncated-normal\", mean = 50, sd = 1, "
                        "min = 60, max = 70 }\n"),
              HasSubstr("holds only"));
}

TEST(StudyFile, RejectsValuesOutsideTheKeysRange) {
  // target.mass must be > 0 (docs/scenarios.md).
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"uniform\", min = -1, max = 2 }\n"),
              AllOf(HasSubstr("target.mass"), HasSubstr("-1 is not an allowed value")));
}

TEST(StudyFile, RejectsBadStudySettings) {
  const std::string dist = "\"target.mass\" = { dist = \"uniform\", min = 40, max = 60 }\n";
  EXPECT_THAT(LoadError(dist, "samples = 0\nseed = 1\n"),
              HasSubstr("study.samples = 0 must be an integer from 1"));
  EXPECT_THAT(LoadError(dist, "samples = 5\n"), HasSubstr("missing study.seed"));
  EXPECT_THAT(LoadError(dist, "samples = 5\nseed = 1\nthreads = 2\n"),
              HasSubstr("unknown key study.threads: allowed are scenario, samples, seed, set"));
  EXPECT_THAT(LoadError(dist, "samples = 5\nseed = 1\nset = [\"target.mas=3\"]\n"),
              HasSubstr("unknown key"));
  EXPECT_THAT(LoadError("", "samples = 5\nseed = 1\n"), HasSubstr("no [distributions]"));
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"uniform\", min = 40 max = 60 }\n"),
              HasSubstr("TOML syntax error"));
}

TEST(StudyFile, AcceptsDottedKeysAndAppliesSetOverrides) {
  const Study study = Load("target.mass = { dist = \"uniform\", min = 40, max = 60 }\n",
                           "samples = 3\nseed = 1\nset = [\"run.t_max=30\"]\n");
  EXPECT_EQ(study.keys(), std::vector<std::string>{"target.mass"});
  EXPECT_EQ(study.base().GetNumber("run.t_max"), 30.0);
}

TEST(Sampling, DependsOnTheStudySeedAndIndexOnly) {
  const std::string dist =
      "\"target.mass\" = { dist = \"normal\", mean = 50, sd = 5 }\n"
      "\"target.offset\" = { dist = \"uniform\", min = 0, max = 0.04 }\n";
  const Study a = Load(dist), b = Load(dist);
  // Any order of drawing gives the same values for a given index.
  const std::vector<double> a7 = a.Draw(7);
  for (int k = 9; k >= 0; --k) b.Draw(k);
  EXPECT_EQ(b.Draw(7), a7);
  EXPECT_NE(a.Draw(6), a7);
  EXPECT_NE(Load(dist, "samples = 10\nseed = 8\n").Draw(7), a7);
  EXPECT_NE(SampleSeed(7, 1), SampleSeed(7, 0));
  EXPECT_NE(SampleSeed(7, 0), SampleSeed(8, 0));
}

TEST(Sampling, ZeroSpreadGivesTheNominalValues) {
  const Study study = Load(
      "\"target.mass\" = { dist = \"normal\", mean = 50, sd = 0 }\n"
      "\"target.offset\" = { dist = \"uniform\", min = 0.02, max = 0.02 }\n"
      "\"contact.damping\" = { dist = \"truncated-normal\", mean = 6, sd = 0, min = 0, max = 9 }\n"
      "\"contact.stiffness\" = { dist = \"log-normal\", median = 900, sigma = 0 }\n"
      "\"control.k_h\" = { dist = \"choice\", values = [10] }\n");
  for (int k = 0; k < 5; ++k) {
    // Sorted keys: damping, stiffness, k_h, mass, offset. exp(log(900)) may differ from 900
    // in the last bit.
    const std::vector<double> x = study.Draw(k);
    EXPECT_EQ(x[0], 6.0);
    EXPECT_NEAR(x[1], 900.0, 1e-12);
    EXPECT_EQ(x[2], 10.0);
    EXPECT_EQ(x[3], 50.0);
    EXPECT_EQ(x[4], 0.02);
  }
}

// Moments of many draws against the distributions' own: n = 40000 samples, so the standard
// error of a mean is sd / 200 and the tolerances below are about 4 standard errors.
TEST(Sampling, DrawsFollowTheirDistributions) {
  const Study study = Load(
      "\"target.mass\" = { dist = \"normal\", mean = 50, sd = 5 }\n"
      "\"target.offset\" = { dist = \"uniform\", min = 0.01, max = 0.03 }\n"
      "\"contact.damping\" = { dist = \"truncated-normal\", mean = 6, sd = 2, min = 6, max = 100 "
      "}\n"
      "\"contact.stiffness\" = { dist = \"log-normal\", median = 900, sigma = 0.5 }\n"
      "\"control.k_h\" = { dist = \"choice\", values = [5, 10, 20], weights = [1, 2, 1] }\n",
      "samples = 40000\nseed = 3\n");
  const int n = 40000;
  double mass_sum = 0, mass_sq = 0, offset_sum = 0, damping_sum = 0;
  double offset_min = 1, offset_max = 0, damping_min = 1e9;
  int stiffness_below_median = 0;
  std::map<double, int> k_h;
  for (int k = 0; k < n; ++k) {
    const std::vector<double> x = study.Draw(k);  // damping, stiffness, k_h, mass, offset
    damping_sum += x[0];
    damping_min = std::min(damping_min, x[0]);
    stiffness_below_median += x[1] < 900.0;
    ++k_h[x[2]];
    mass_sum += x[3];
    mass_sq += x[3] * x[3];
    offset_sum += x[4];
    offset_min = std::min(offset_min, x[4]);
    offset_max = std::max(offset_max, x[4]);
  }
  const double mass_mean = mass_sum / n;
  EXPECT_NEAR(mass_mean, 50.0, 0.1);
  EXPECT_NEAR(std::sqrt(mass_sq / n - mass_mean * mass_mean), 5.0, 0.07);
  EXPECT_NEAR(offset_sum / n, 0.02, 0.02 / std::sqrt(12.0) / 200 * 4);
  EXPECT_GE(offset_min, 0.01);
  EXPECT_LT(offset_max, 0.03);
  // A normal cut at its mean is a half-normal: mean 6 + 2 sqrt(2 / pi) = 7.5958.
  EXPECT_NEAR(damping_sum / n, 6.0 + 2.0 * std::sqrt(2.0 / M_PI), 0.02);
  EXPECT_GE(damping_min, 6.0);
  // Half the log-normal's draws fall below its median (binomial sd 100).
  EXPECT_NEAR(stiffness_below_median, n / 2, 400);
  // Weights 1:2:1 (binomial sd of a count about 87-100).
  EXPECT_NEAR(k_h[5.0], n / 4, 400);
  EXPECT_NEAR(k_h[10.0], n / 2, 400);
  EXPECT_NEAR(k_h[20.0], n / 4, 400);
  EXPECT_EQ(k_h.size(), 3u);
}

// An integer key (the sensing noise's seed) takes integers: a uniform-integer hits every value
// of [min, max] (both ends included) equally often, and a continuous dist is refused at load
// instead of making every sample INVALID.
TEST(Sampling, UniformIntegerDrawsEveryIntegerOfTheRangeEquallyOften) {
  const Study study =
      Load("\"control.noise_seed\" = { dist = \"uniform-integer\", min = 3, max = 7 }\n",
           "samples = 25000\nseed = 11\n");
  std::map<double, int> count;
  for (int k = 0; k < 25000; ++k) ++count[study.Draw(k)[0]];
  ASSERT_EQ(count.size(), 5u);
  for (const auto& [value, n] : count) {
    EXPECT_EQ(value, std::floor(value));
    EXPECT_GE(value, 3.0);
    EXPECT_LE(value, 7.0);
    EXPECT_NEAR(n, 5000, 300) << value;  // binomial sd 63
  }
  // The drawn value reaches the scenario as that integer.
  EXPECT_EQ(study.Resolve(0).Build().sensing.seed, static_cast<int64_t>(study.Draw(0)[0]));
}

TEST(StudyFile, RefusesAContinuousDistributionOnAnIntegerKey) {
  EXPECT_THAT(
      LoadError("\"control.noise_seed\" = { dist = \"uniform\", min = 0, max = 9 }\n"),
      AllOf(HasSubstr("test.study.toml:"), HasSubstr("control.noise_seed is an integer key"),
            HasSubstr("uniform-integer")));
  EXPECT_THAT(LoadError("\"control.noise_seed\" = { dist = \"choice\", values = [1, 2.5] }\n"),
              HasSubstr("integer key"));
  EXPECT_THAT(LoadError("\"target.mass\" = { dist = \"uniform-integer\", min = 40.5, max = 60 }\n"),
              HasSubstr("min = 40.5 must be an integer"));
  EXPECT_EQ(LoadError("\"control.noise_seed\" = { dist = \"choice\", values = [1, 2, 5] }\n"), "");
}

TEST(RunsCsv, RowsRoundTripExactlyWithTheMessageAsWritten) {
  RunRow row;
  row.sample = 12;
  row.seed = 18446744073709551615ull;
  row.values = {0.1, 1.0 / 3.0};
  row.outcome = "CAPTURED";
  row.metrics.assign(MetricColumns().size(), 0.0);
  row.metrics[0] = 45.36212345678901;
  row.metrics[1] = NAN;
  row.message = "generalised Jacobian singular, \"J_g\"\nbelow 1e-6";
  row.wall_time = 0.25;
  std::string line = FormatRow(row);
  // The message is one RFC 4180 field: quoted, its quotes doubled, its comma and line
  // break kept (before issue 18 they became "; ' " and a space).
  EXPECT_NE(line.find(",\"generalised Jacobian singular, \"\"J_g\"\"\nbelow 1e-6\","),
            std::string::npos)
      << line;
  ASSERT_EQ(line.back(), '\n');
  line.pop_back();
  const RunRow back = ParseRow(line, 2);
  EXPECT_EQ(back.sample, 12);
  EXPECT_EQ(back.seed, row.seed);
  EXPECT_EQ(back.values, row.values);
  EXPECT_EQ(back.outcome, "CAPTURED");
  EXPECT_EQ(back.metrics[0], row.metrics[0]);
  EXPECT_TRUE(std::isnan(back.metrics[1]));
  EXPECT_EQ(back.message, row.message);
  EXPECT_EQ(back.wall_time, 0.25);
  EXPECT_THROW(ParseRow("1,2,3", 2), std::runtime_error);
  EXPECT_THROW(ParseRow(line + "\n" + line, 2), std::runtime_error);  // two records
}

TEST(RunsCsv, AMessageWithoutCommasQuotesOrLineBreaksIsWrittenUnquoted) {
  RunRow row;
  row.sample = 1;
  row.seed = 2;
  row.outcome = "FAULT";
  row.metrics.assign(MetricColumns().size(), 1.0);
  row.message = "CVODE error -3 at t = 1.5 s";
  const std::string line = FormatRow(row);
  EXPECT_EQ(line.find('"'), std::string::npos) << line;
  EXPECT_NE(line.find(",CVODE error -3 at t = 1.5 s,"), std::string::npos) << line;
}

// Resume after a kill: rows whose messages hold quoted commas and line breaks are kept whole,
// and a record torn inside its quoted message (the line break written, the closing quote not)
// is cut off, not read as a row.
TEST(RunsCsv, ResumeKeepsQuotedMessagesAndCutsARecordTornInsideItsQuotes) {
  const Study study = Load("\"target.mass\" = { dist = \"uniform\", min = 100, max = 200 }\n",
                           "samples = 4\nseed = 7\n");
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("recap-study-test-resume-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  auto row_of = [&](int64_t sample, const std::string& message) {
    RunRow row;
    row.sample = sample;
    row.seed = SampleSeed(study.seed(), sample);
    row.values = study.Draw(sample);
    row.outcome = "FAULT";
    row.metrics.assign(MetricColumns().size(), NAN);
    row.message = message;
    row.wall_time = 0.5;
    return row;
  };
  const std::string first = "CVODE: at t = 1.5, \"mxstep\" reached\nsecond line";
  {
    StudyFolder folder(study, dir, false);
    folder.Append(row_of(0, first));
    folder.Append(row_of(2, "plain"));
  }
  const std::filesystem::path runs = dir / "runs.csv";
  const std::string whole = FormatRow(row_of(1, "torn, here\nand"));
  {
    std::ofstream out(runs, std::ios::app | std::ios::binary);
    out << whole.substr(0, whole.find("here\n") + 5);  // up to the line break in the quotes
  }
  {
    StudyFolder folder(study, dir, false);
    EXPECT_EQ(folder.resumed(), 2);
    const std::vector<RunRow> rows = folder.Rows();
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows[0].message, first);
    EXPECT_EQ(rows[1].message, "plain");
    EXPECT_EQ(folder.Pending(), (std::vector<int64_t>{1, 3}));
    folder.Append(row_of(1, "torn, here\nand"));
  }
  StudyFolder again(study, dir, false);
  EXPECT_EQ(again.resumed(), 3);
  EXPECT_EQ(again.Rows()[2].message, "torn, here\nand");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace recap::studies
