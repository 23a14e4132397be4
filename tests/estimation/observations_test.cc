// The observation log: what the simulator writes is what the estimator reads, and bad logs
// are rejected with the line and column at fault.
#include <gtest/gtest.h>

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "paper_logs.h"
#include "recap/estimation/estimator.h"

namespace recap::estimation {
namespace {

using testing::kDeg;
using testing::PaperLog;
using testing::PaperRun;

TEST(ObservationLog, SamplesExactlyAtTheRateWithTheLastLinkAngleOfMODEL2) {
  const ObservationLog log = PaperLog();
  ASSERT_GT(log.samples.size(), 4000u);
  for (size_t i = 0; i < log.samples.size(); ++i) {
    ASSERT_NEAR(log.samples[i].t, 0.01 * static_cast<double>(i), 1e-9) << i;
  }
  // At t = 0 the paper's joint angles put link 3 of arm 1 along +x and of arm 2 along -x
  // (MODEL.md 2, "check of the convention").
  EXPECT_NEAR(std::remainder(log.samples[0].arms[0].angle, 2 * M_PI), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(std::remainder(log.samples[0].arms[1].angle, 2 * M_PI)), M_PI, 1e-12);
  EXPECT_NEAR(log.meta.target_radius, 0.35, 0);
  EXPECT_NEAR(log.meta.tip_radius[1], 0.1, 0);
  ASSERT_TRUE(log.meta.truth.has_value());
  EXPECT_EQ(log.meta.truth->mass, 50.0);
}

TEST(ObservationLog, AttitudeIsUnwrappedAcrossTheMotionCaptureWrap) {
  // The target spins at 10 deg/s for tens of seconds: its attitude passes pi and the log
  // wraps it; the reader's attitude must stay continuous (steps well below a degree).
  const ObservationLog log = PaperLog();
  double largest_step = 0;
  for (size_t i = 1; i < log.samples.size(); ++i) {
    largest_step =
        std::max(largest_step, std::abs(log.samples[i].target.z() - log.samples[i - 1].target.z()));
  }
  EXPECT_LT(largest_step, 0.5 * kDeg);
  EXPECT_GT(std::abs(log.samples.back().target.z() - log.samples.front().target.z()), 0.5);
}

TEST(ObservationLog, NoiseHasTheRequestedSigmaAndDependsOnlyOnTheSeed) {
  const ObservationLog clean = PaperLog(0, 0, 1);
  const ObservationLog a = PaperLog(1e-3, 0.5 * kDeg, 5), b = PaperLog(1e-3, 0.5 * kDeg, 5);
  double sx = 0, sa = 0;
  for (size_t i = 0; i < clean.samples.size(); ++i) {
    ASSERT_EQ(a.samples[i].target, b.samples[i].target);
    sx += std::pow(a.samples[i].target.x() - clean.samples[i].target.x(), 2);
    sa += std::pow(a.samples[i].target.z() - clean.samples[i].target.z(), 2);
    EXPECT_EQ(a.samples[i].arms[0].tip, clean.samples[i].arms[0].tip);  // encoders: exact
  }
  const double n = static_cast<double>(clean.samples.size());
  EXPECT_NEAR(std::sqrt(sx / n), 1e-3, 0.05e-3);
  EXPECT_NEAR(std::sqrt(sa / n), 0.5 * kDeg, 0.05 * 0.5 * kDeg);
}

TEST(ObservationLog, MalformedLogsNameTheProblem) {
  const std::string header =
      "t_s,target_x_m,target_y_m,target_attitude_rad,tip_1_x_m,tip_1_y_m,link_1_angle_rad,"
      "tip_2_x_m,tip_2_y_m,link_2_angle_rad\n";
  try {
    ParseObservationCsv("t_s,target_x_m\n0,1\n", "a.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("missing column target_y_m"), std::string::npos);
  }
  try {
    ParseObservationCsv(header + "0,0,0,0,0,0,0,0,0,0\n0.01,0,x,0,0,0,0,0,0,0\n", "b.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("b.csv:3: column target_y_m: 'x'"), std::string::npos)
        << e.what();
  }
  try {
    ParseObservationCsv(header + "0,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0\n", "c.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("c.csv:3: column t_s: time 0 does not increase"),
              std::string::npos)
        << e.what();
  }
  try {  // a row cut short names the first column it lacks
    ParseObservationCsv(header + "0,0,0,0,0,0,0,0,0,0\n0.01,0,0,0,0,0\n", "d.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("d.csv:3: 6 cells"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("column link_1_angle_rad and after"), std::string::npos)
        << e.what();
  }
  try {  // a missing time is not a dropout
    ParseObservationCsv(header + "0,0,0,0,0,0,0,0,0,0\n,0,0,0,0,0,0,0,0,0\n", "e.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("e.csv:3: column t_s: the time is missing"),
              std::string::npos)
        << e.what();
  }
}

// Observation logs are RFC 4180 CSV: a spreadsheet's export may quote cells and end lines
// with CRLF, a comment line may stand between rows; malformed quoting is an error at
// file:line:col.
TEST(ObservationLog, QuotedCellsCrlfAndCommentsReadAndABadQuoteNamesLineAndColumn) {
  const std::string header =
      "t_s,target_x_m,target_y_m,target_attitude_rad,tip_1_x_m,tip_1_y_m,link_1_angle_rad,"
      "tip_2_x_m,tip_2_y_m,link_2_angle_rad\n";
  const std::string plain = header + "0,0.5,0,0,0,0,0,0,0,0\n0.01,0.5,0,0,0,0,0,0,0,0\n";
  const std::string quoted =
      "# exported by hand\r\n\"t_s\",target_x_m,target_y_m,target_attitude_rad,tip_1_x_m,"
      "tip_1_y_m,link_1_angle_rad,tip_2_x_m,tip_2_y_m,link_2_angle_rad\r\n"
      "0, \"0.5\" ,0,0,0,0,0,0,0,0\r\n# a comment between rows\r\n0.01,\"0.5\",0,0,0,0,0,0,0,0\r\n";
  const ObservationLog a = ParseObservationCsv(plain, "plain.csv");
  const ObservationLog b = ParseObservationCsv(quoted, "quoted.csv");
  ASSERT_EQ(b.samples.size(), 2u);
  EXPECT_EQ(b.samples[1].t, a.samples[1].t);
  EXPECT_EQ(b.samples[1].target, a.samples[1].target);
  try {
    ParseObservationCsv(header + "0,0,0,0,0,0,0,0,0,0\n0.01,0,0\"5,0,0,0,0,0,0,0\n", "q.csv");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("q.csv:3:9: a double quote inside an unquoted field"),
              std::string::npos)
        << e.what();
  }
}

// The paper log's CSV text, its rows split into cells (header first).
std::vector<std::vector<std::string>> PaperCells() {
  const planner::Scenario sc = testing::Paper100Hz();
  planner::ObservationOptions o;
  o.rate_hz = 100;
  std::istringstream in(planner::ObservationCsv(PaperRun(), sc, o));
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream l(line);
    for (std::string cell; std::getline(l, cell, ',');) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

std::string Join(const std::vector<std::vector<std::string>>& rows) {
  std::string text;
  for (const auto& row : rows) {
    for (size_t c = 0; c < row.size(); ++c) text += (c ? "," : "") + row[c];
    text += "\n";
  }
  return text;
}

int Column(const std::vector<std::string>& header, const std::string& name) {
  return static_cast<int>(std::find(header.begin(), header.end(), name) - header.begin());
}

// Motion capture loses the markers now and then: those rows (empty or NaN cells) are missing
// observations, skipped and counted, and the rest of the log reads as before.
TEST(ObservationLog, DropoutRowsAreSkippedAsMissingObservations) {
  auto rows = PaperCells();
  const ObservationLog full = ParseObservationCsv(Join(rows), "full.csv");
  const int x = Column(rows[0], "target_x_m"), a = Column(rows[0], "target_attitude_rad");
  for (int i = 100; i < 110; ++i) rows[i][x] = "";      // file lines 101-110
  rows[500][a] = "NaN";                                  // line 501
  rows[501][x] = "nan";                                  // line 502
  const ObservationLog log = ParseObservationCsv(Join(rows), "gaps.csv");
  ASSERT_EQ(log.skipped_lines.size(), 12u);
  EXPECT_EQ(log.skipped_lines.front(), 101);
  EXPECT_EQ(log.skipped_lines.back(), 502);
  ASSERT_EQ(log.samples.size(), full.samples.size() - 12);
  // The kept rows are the others, unchanged (row k of the file is sample k - 1).
  EXPECT_EQ(log.samples[98].t, full.samples[98].t);
  EXPECT_EQ(log.samples[99].t, full.samples[109].t);
  EXPECT_EQ(log.samples.back().target, full.samples.back().target);
}

// A spinning target's attitude across a dropout longer than half a turn: carried on at the
// rate of the samples before it, the unwrapping keeps the turn that a nearest-value unwrap
// (|step| < pi) would lose. An already unwrapped column reads the same as a wrapped one.
TEST(ObservationLog, UnwrappingKeepsTheTurnsAcrossADropoutAndReadsUnwrappedAngles) {
  const std::string header =
      "t_s,target_x_m,target_y_m,target_attitude_rad,tip_1_x_m,tip_1_y_m,link_1_angle_rad,"
      "tip_2_x_m,tip_2_y_m,link_2_angle_rad\n";
  const double rate = 8.0;  // [rad/s]: 0.6 s of dropout is 4.8 rad, beyond pi
  std::string wrapped = header, unwrapped = header;
  for (int i = 0; i < 300; ++i) {
    const double t = 0.01 * i, angle = 0.3 + rate * t;
    const bool lost = i >= 100 && i < 160;
    wrapped +=
        fmt::format("{},0,0,{},1,0,0,-1,0,0\n", t,
                    lost ? std::string() : fmt::format("{:.12g}", std::remainder(angle, 2 * M_PI)));
    unwrapped += fmt::format("{},0,0,{:.12g},1,0,0,-1,0,0\n", t, angle);
  }
  const ObservationLog a = ParseObservationCsv(wrapped, "w.csv");
  const ObservationLog b = ParseObservationCsv(unwrapped, "u.csv");
  ASSERT_EQ(a.samples.size(), 240u);
  EXPECT_EQ(a.skipped_lines.size(), 60u);
  for (const ObservationSample& s : a.samples) {
    ASSERT_NEAR(s.target.z(), 0.3 + rate * s.t, 1e-9) << s.t;
  }
  for (const ObservationSample& s : b.samples) ASSERT_NEAR(s.target.z(), 0.3 + rate * s.t, 1e-9);
}

// Degrees, as motion-capture software often exports them: declared by the column names or
// by the sidecar, they read as the radian log does; undeclared, they are refused with the
// column, the line and how to declare them.
TEST(ObservationLog, DegreesAreReadWhenDeclaredAndRefusedWithAdviceWhenNot) {
  auto rows = PaperCells();
  const ObservationLog radians = ParseObservationCsv(Join(rows), "rad.csv");
  auto degrees = rows;
  std::vector<int> angles;
  for (const char* name : {"target_attitude_rad", "link_1_angle_rad", "link_2_angle_rad"}) {
    angles.push_back(Column(rows[0], name));
  }
  for (size_t i = 1; i < degrees.size(); ++i) {
    for (int c : angles) degrees[i][c] = fmt::format("{:.17g}", std::stod(rows[i][c]) * 180 / M_PI);
  }
  auto named = degrees;
  for (int c : angles) named[0][c].replace(named[0][c].size() - 3, 3, "deg");
  const ObservationLog by_name = ParseObservationCsv(Join(named), "deg.csv");
  const ObservationLog by_unit =
      ParseObservationCsv(Join(degrees), "deg.csv", AngleUnit::kDegrees);
  ASSERT_EQ(by_name.samples.size(), radians.samples.size());
  EXPECT_TRUE(by_name.angles_in_degrees);
  for (size_t i = 0; i < radians.samples.size(); i += 97) {
    EXPECT_NEAR(by_name.samples[i].target.z(), radians.samples[i].target.z(), 1e-12) << i;
    EXPECT_NEAR(by_unit.samples[i].arms[1].angle, radians.samples[i].arms[1].angle, 1e-12) << i;
  }
  nlohmann::json sidecar = {{"units", {{"angle", "deg"}}}};
  EXPECT_EQ(SidecarAngleUnit(sidecar), AngleUnit::kDegrees);
  try {
    ParseObservationCsv(Join(degrees), "undeclared.csv");
    FAIL() << "degrees read as radians";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("undeclared.csv:"), std::string::npos) << m;
    EXPECT_NE(m.find("look like degrees"), std::string::npos) << m;
    EXPECT_NE(m.find("column target_attitude_rad"), std::string::npos) << m;
    EXPECT_NE(m.find("\"units\": {\"angle\": \"deg\"}"), std::string::npos) << m;
  }
  auto links_only = degrees;  // the attitude in radians, the link angles in degrees
  for (size_t i = 1; i < rows.size(); ++i) links_only[i][angles[0]] = rows[i][angles[0]];
  try {
    ParseObservationCsv(Join(links_only), "links.csv");
    FAIL() << "degree link angles read as radians";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("links.csv:2: column link_2_angle_rad = 180"),
              std::string::npos)
        << e.what();
  }
  try {
    ParseObservationCsv(Join(named), "both.csv", AngleUnit::kRadians);
    FAIL() << "a _deg column under a radian declaration";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("target_attitude_deg"), std::string::npos) << e.what();
  }
}

// The sidecar's known values: "known_values" as written now, "truth" in older files.
TEST(ObservationLog, SidecarKnownValuesAreReadUnderTheirNewAndOldName) {
  ObservationMeta now, old;
  ApplySidecar({{"known_values", {{"mass_kg", 50.0}, {"stiffness_n_per_m", 900.0}}}}, &now);
  ApplySidecar({{"truth", {{"mass_kg", 51.0}}}}, &old);
  ASSERT_TRUE(now.truth && old.truth);
  EXPECT_EQ(now.truth->mass, 50.0);
  EXPECT_EQ(now.truth->stiffness, 900.0);
  EXPECT_EQ(old.truth->mass, 51.0);
  planner::ObservationOptions o;
  o.rate_hz = 100;
  EXPECT_TRUE(planner::ObservationSidecar(testing::Paper100Hz(), o).contains("known_values"));
}

TEST(Estimate, ALogWithoutImpactIsRejectedNamingWhatCannotBeIdentified) {
  // The approach only: the log ends 0.2 s before the first contact (which comes at about
  // 1 s, so a whole second earlier would leave no sample at all).
  ObservationLog log = PaperLog(1e-3, 0.5 * kDeg, 3);
  const double first_onset = PaperRun().impact_log.at(0).onset;
  while (!log.samples.empty() && log.samples.back().t > first_onset - 0.2) log.samples.pop_back();
  ASSERT_GT(log.samples.size(), 50u);
  try {
    Estimate(log, EstimationOptions{});
    FAIL() << "a log without impact was fitted";
  } catch (const NotIdentifiable& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no impact"), std::string::npos) << m;
    EXPECT_NE(m.find("mass, inertia and friction cannot be identified"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace recap::estimation
