// A report from a short paper-simulation run (t_max = 8 s) made through the library: every
// file is there, the HTML is well-formed and self-contained, and the tables hold the numbers
// of summary.json and events.csv.
#include "recap/reports/report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <nlohmann/json.hpp>

#include "recap/common/output.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "recap/reports/csv.h"
#include "recap/reports/table.h"
#include "report_checks.h"

namespace fs = std::filesystem;
using namespace recap::reports::testing;

namespace {

class ShortRunReport : public ::testing::Test {
 protected:
  // One run and one report per test process (CTest runs each test case in its own process,
  // possibly two at a time, so the folder is per process).
  static void SetUpTestSuite() {
    dir_ = fs::path(RECAP_BINARY_DIR) / "tests" / "reports" /
           ("short-run-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    auto doc = recap::planner::ScenarioDocument::FromFile(std::string(RECAP_SOURCE_DIR) +
                                                          "/scenarios/paper-simulation.toml");
    doc.Set("run.t_max=8");
    const auto scenario = doc.Build();
    const auto result = recap::planner::Simulate(scenario);
    {
      recap::common::ResultDirectory out(dir_, true);
      recap::common::WriteFileAtomically(
          out.Path("summary.json"), recap::planner::SummaryJson(result, doc.ToJson()).dump(2));
      recap::common::WriteFileAtomically(out.Path("timeseries.csv"),
                                          recap::planner::TimeseriesCsv(result, scenario));
      recap::common::WriteFileAtomically(out.Path("events.csv"),
                                          recap::planner::EventsCsv(result));
      recap::common::WriteFileAtomically(out.Path("scenario.toml"), doc.ToToml());
      out.Commit();
    }
    recap::reports::ReportOptions o;
    o.inputs = {dir_};
    o.out = dir_ / "report";
    o.force = true;
    summary_ = new recap::reports::ReportSummary(recap::reports::WriteReport(o));
  }
  static void TearDownTestSuite() {
    delete summary_;
    summary_ = nullptr;
    fs::remove_all(dir_);
  }
  static fs::path Out() { return dir_ / "report"; }
  static nlohmann::json Json(const fs::path& p) { return nlohmann::json::parse(ReadFile(p)); }
  static LatexTable Tex(const std::string& name) {
    LatexTable t;
    std::string error;
    EXPECT_TRUE(ParseLatexTable(ReadFile(Out() / "tables" / (name + ".tex")), &t, &error))
        << name << ": " << error;
    return t;
  }

  static fs::path dir_;
  static recap::reports::ReportSummary* summary_;
};

fs::path ShortRunReport::dir_;
recap::reports::ReportSummary* ShortRunReport::summary_ = nullptr;

TEST_F(ShortRunReport, HasEveryFileIsWellFormedAndLoadsNothingExternal) {
  for (const char* f : {"report.html", "report.md"}) EXPECT_TRUE(fs::exists(Out() / f)) << f;
  for (const char* f :
       {"fig8-snapshots", "fig9-time-histories", "fig10-momentum", "fig14-joints-and-motion"}) {
    for (const char* ext : {".svg", ".png", ".pdf", ".gp", ".dat"}) {
      EXPECT_TRUE(fs::exists(Out() / "figures" / (std::string(f) + ext))) << f << ext;
    }
    for (const char* ext : {".tex", ".pdf"}) {
      EXPECT_TRUE(fs::exists(Out() / "figures" / "latex" / (std::string(f) + ext))) << f << ext;
    }
    // The PDF is a vector PDF of one column: 3.5 in = 252 bp wide.
    const std::string pdf = ReadFile(Out() / "figures" / (std::string(f) + ".pdf"));
    EXPECT_EQ(pdf.rfind("%PDF-", 0), 0u) << f;
    EXPECT_NE(pdf.find("/MediaBox [ 0 0 252 "), std::string::npos) << f;
  }
  for (const char* t : {"summary", "impacts"}) {
    for (const char* ext : {".csv", ".md", ".tex"}) {
      EXPECT_TRUE(fs::exists(Out() / "tables" / (std::string(t) + ext))) << t << ext;
    }
  }
  EXPECT_EQ(summary_->figures,
            (std::vector<std::string>{"fig8-snapshots", "fig9-time-histories", "fig10-momentum",
                                      "fig14-joints-and-motion"}));
  EXPECT_EQ(summary_->tables, (std::vector<std::string>{"summary", "impacts"}));
  // Well-formed (xmllint), nothing external, every linked file exists, every file linked.
  for (const std::string& p : ReportFolderProblems(Out())) ADD_FAILURE() << p;
  // The player is there, with its controls.
  const std::string html = ReadFile(Out() / "report.html");
  for (const char* s :
       {"class=\"player\"", "class=\"play\"", "class=\"step\"", "class=\"slider\""}) {
    EXPECT_NE(html.find(s), std::string::npos) << s;
  }
}

TEST_F(ShortRunReport, SummaryTableHoldsTheNumbersOfSummaryJson) {
  const nlohmann::json s = Json(dir_ / "summary.json");
  const LatexTable t = Tex("summary");
  ASSERT_EQ(t.header.size(), 3u);
  auto number = [&](const nlohmann::json& j, const std::string& key) {
    EXPECT_TRUE(j.contains(key)) << "summary.json has no " << key;
    return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
  };
  const std::vector<std::pair<std::string, double>> expected = {
      {"capture time t_c", number(s, "capture_time_s")},
      {"end time", number(s, "end_time_s")},
      {"impacts, arm 1", number(s, "impacts_arm_1")},
      {"impacts, arm 2", number(s, "impacts_arm_2")},
      {"peak contact force", number(s, "peak_contact_force_N")},
      {"peak joint torque", number(s, "peak_joint_torque_Nm")},
      {"peak base attitude", number(s, "peak_base_attitude_deg")},
      {"final target spin", number(s, "final_target_spin_deg_s")},
      {"final relative speed", number(s, "final_relative_speed_m_s")},
      {"momentum drift, linear", number(s, "momentum_drift_linear")},
      {"momentum drift, angular", number(s, "momentum_drift_angular")},
      {"energy dissipated", number(s, "energy_dissipated_J")},
  };
  EXPECT_EQ(t.rows.size(), expected.size() + 1);  // and the outcome
  // Physics only: the run's wall time is bookkeeping, in summary.json but not in the table.
  EXPECT_EQ(t.Row("wall time"), nullptr);
  EXPECT_EQ(ReadFile(Out() / "tables" / "summary.md").find("wall time"), std::string::npos);
  for (const auto& [label, value] : expected) {
    const auto* row = t.Row(label);
    ASSERT_NE(row, nullptr) << label;
    EXPECT_EQ(CompareNumber(label, (*row)[1], value), "");
  }
  ASSERT_NE(t.Row("outcome"), nullptr);
  EXPECT_EQ(UnescapeLatex((*t.Row("outcome"))[1]), s["outcome"].get<std::string>());
  // The CSV keeps every number at full precision: it round-trips to the JSON exactly.
  const auto csv = recap::reports::ReadCsvFile(Out() / "tables" / "summary.csv");
  ASSERT_EQ(csv.rows.size(), t.rows.size());
  for (size_t r = 0; r < csv.rows.size(); ++r) {
    for (const auto& [label, value] : expected) {
      if (csv.Text(r, 0) == label && std::isfinite(value)) {
        EXPECT_EQ(csv.Number(r, 1), value) << label;
      }
    }
  }
}

TEST_F(ShortRunReport, ImpactTableHoldsTheNumbersOfEventsCsv) {
  const auto ev = recap::reports::ReadCsvFile(dir_ / "events.csv");
  ASSERT_GE(ev.rows.size(), 2u) << "the 8 s run should have at least two impacts";
  const LatexTable t = Tex("impacts");
  ASSERT_EQ(t.rows.size(), ev.rows.size());
  const std::vector<std::pair<std::string, std::string>> columns = {
      {"impact", "impact"},
      {"arm", "arm"},
      {"onset [s]", "onset_s"},
      {"release [s]", "release_s"},
      {"duration [s]", "duration_s"},
      {"F_max [N]", "peak_force_N"},
      {"J_n [N s]", "normal_impulse_Ns"},
      {"J_t [N s]", "friction_impulse_Ns"},
      {"omega_t before [deg/s]", "spin_before_deg_s"},
      {"omega_t after [deg/s]", "spin_after_deg_s"},
      {"Delta v [m/s]", "speed_change_m_s"},
  };
  EXPECT_EQ(t.header.size(), columns.size());
  for (const auto& [header, csv_column] : columns) {
    const int c = t.Column(header);
    ASSERT_GE(c, 0) << header;
    ASSERT_TRUE(ev.Has(csv_column)) << csv_column;
    for (size_t r = 0; r < ev.rows.size(); ++r) {
      EXPECT_EQ(CompareNumber(header + " row " + std::to_string(r + 1), t.rows[r][c],
                              ev.Number(r, ev.Column(csv_column))),
                "");
    }
  }
}

TEST_F(ShortRunReport, LatexTablesTypesetNumbersWithSiunitxAndSymbolsInMath) {
  const std::string summary = ReadFile(Out() / "tables" / "summary.tex");
  const std::string impacts = ReadFile(Out() / "tables" / "impacts.tex");
  // Numbers in siunitx S columns sized to them, decimal points aligned.
  const LatexTable s = Tex("summary"), i = Tex("impacts");
  EXPECT_EQ(s.spec.rfind("lS[table-format=", 0), 0u) << s.spec;
  EXPECT_NE(i.spec.find("S[table-format=2.3]"), std::string::npos) << i.spec;  // onset 45.362
  // Symbols in math mode, units by \si.
  EXPECT_NE(summary.find("capture time $t_c$"), std::string::npos);
  EXPECT_NE(summary.find("\\si{\\degree\\per\\second}"), std::string::npos);
  EXPECT_NE(impacts.find("$\\omega_t$ before"), std::string::npos);
  EXPECT_EQ(summary.find("t\\_c"), std::string::npos) << "t_c as text";
  EXPECT_EQ(summary.find("deg/s"), std::string::npos) << "a unit as text";
  // The 11-column impact table is too wide for a column: it is set sideways.
  EXPECT_EQ(i.header.size(), 11u);
  EXPECT_NE(impacts.find("\\begin{sidewaystable}"), std::string::npos);
  EXPECT_NE(summary.find("\\begin{table}"), std::string::npos);
  // No straight double quote survives (it prints as a closing quote).
  EXPECT_EQ(summary.find('"'), std::string::npos);
  EXPECT_EQ(recap::reports::EscapeLatex("the \"paper\" and 'its' data"),
            "the ``paper'' and `its' data");
}

TEST_F(ShortRunReport, FigureFourteenHasTheJointAnglesAndMotionOfTheTimeSeries) {
  // The paper's Figure 14 panels: joints of arm 1 and arm 2, chaser position and attitude,
  // target velocity and spin, every one the time series' own column.
  const auto ts = recap::reports::ReadCsvFile(dir_ / "timeseries.csv");
  const std::string dat = ReadFile(Out() / "figures" / "fig14-joints-and-motion.dat");
  std::istringstream in(dat);
  std::string header;
  std::getline(in, header);
  std::vector<std::string> columns;
  {
    std::istringstream h(header.substr(1));
    for (std::string c; h >> c;) columns.push_back(c);
  }
  const std::vector<std::string> expected = {
      "t_s",       "joint_1_1_deg", "joint_1_2_deg", "joint_1_3_deg",     "joint_2_1_deg",
      "joint_2_2_deg", "joint_2_3_deg", "base_x_m", "base_y_m", "base_attitude_deg",
      "target_vx_m_s", "target_vy_m_s", "target_spin_deg_s"};
  EXPECT_EQ(columns, expected);
  size_t row = 0;
  for (std::string line; std::getline(in, line); ++row) {
    ASSERT_LT(row, ts.rows.size());
    std::istringstream l(line);
    for (const std::string& c : columns) {
      double v = 0;
      l >> v;
      const double truth = ts.Number(row, ts.Column(c));
      EXPECT_NEAR(v, truth, 1e-5 * (1 + std::fabs(truth))) << c << " row " << row;
    }
  }
  EXPECT_EQ(row, ts.rows.size());
  // Joint angles move during the capture (the figure is not of constants).
  const auto j = ts.NumberColumn("joint_1_1_deg");
  EXPECT_GT(*std::max_element(j.begin(), j.end()) - *std::min_element(j.begin(), j.end()), 0.1);
}

TEST_F(ShortRunReport, GifForTalksIsAnAnimatedLoopOfTheRequestedFrames) {
  recap::reports::ReportOptions o;
  o.inputs = {dir_};
  o.out = dir_ / "report-gif";
  o.force = true;
  o.gif_frames = 12;
  recap::reports::WriteReport(o);
  const std::string gif = ReadFile(o.out / "animation" / "capture.gif");
  ASSERT_GT(gif.size(), 1000u);
  EXPECT_EQ(gif.substr(0, 6), "GIF89a");
  EXPECT_NE(gif.find("NETSCAPE2.0"), std::string::npos) << "no looping extension";
  // One graphic control extension (21 F9 04) per frame.
  size_t frames = 0;
  for (size_t p = 0; (p = gif.find("\x21\xF9\x04", p)) != std::string::npos; p += 3) ++frames;
  EXPECT_EQ(frames, 12u);
  // Its data: 4 gnuplot indices per frame; the page links the GIF, script and data, and the
  // folder stays sound.
  const std::string dat = ReadFile(o.out / "animation" / "capture.dat");
  size_t blocks = 0;  // each index block ends with two blank lines
  for (size_t p = 0; (p = dat.find("\n\n\n", p)) != std::string::npos; p += 3) ++blocks;
  EXPECT_EQ(blocks, 4u * 12);
  for (const std::string& p : ReportFolderProblems(o.out)) ADD_FAILURE() << p;
  recap::reports::ReportOptions bad = o;
  bad.gif_frames = 1;
  EXPECT_NE(bad.Validate(), "");
}

TEST_F(ShortRunReport, ReportTexWithEveryTableAndFigureCompilesWithPdflatex) {
  const std::string tex = ReadFile(Out() / "report.tex");
  for (const std::string& f : summary_->figures) {
    EXPECT_NE(tex.find("\\input{figures/latex/" + f + ".tex}"), std::string::npos) << f;
  }
  for (const std::string& t : summary_->tables) {
    EXPECT_NE(tex.find("\\input{tables/" + t + ".tex}"), std::string::npos) << t;
  }
  if (!PdflatexAvailable()) {
    GTEST_SKIP() << "pdflatex not found: scripts/install-deps --with-latex installs it";
  }
  for (const std::string& p : PdflatexProblems(Out())) ADD_FAILURE() << p;
}

}  // namespace
