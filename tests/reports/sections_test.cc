// The tune, estimate and montecarlo sections of `recap report`, from small real result
// folders made with the recap binary (RECAP_BINARY): a tuning run of 8 evaluations, a 3 x 3
// landscape, a 20 s observed run and its estimate, a Monte-Carlo study of 8 samples with a
// 15 s t_max. Each report must hold the section's figures and tables as files, name them in
// a well-formed, self-contained report.html, and show the numbers of the result files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <memory>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "recap/reports/csv.h"
#include "report_checks.h"

namespace fs = std::filesystem;
using namespace recap::reports::testing;
using recap::reports::CsvTable;
using recap::reports::ReadCsvFile;

namespace {

const std::string kScenario = std::string(RECAP_SOURCE_DIR) + "/scenarios/paper-simulation.toml";

// A gnuplot data file as its index blocks (separated by two blank lines), each a list of
// rows of numbers; comment lines and single blank lines are skipped.
std::vector<std::vector<std::vector<double>>> DatBlocks(const fs::path& p) {
  std::vector<std::vector<std::vector<double>>> blocks(1);
  std::istringstream in(ReadFile(p));
  std::string line;
  int blank = 0;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) {
      ++blank;
      continue;
    }
    if (blank >= 2 && !blocks.back().empty()) blocks.emplace_back();
    blank = 0;
    if (line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> row;
    std::string f;
    while (fields >> f) row.push_back(f == "NaN" ? NAN : std::stod(f));
    blocks.back().push_back(row);
  }
  return blocks;
}

nlohmann::json Json(const fs::path& p) { return nlohmann::json::parse(ReadFile(p)); }

double Num(const nlohmann::json& j, const std::string& key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
}

class Sections : public ::testing::Test {
 protected:
  // CTest runs every test case in its own process, two at a time: the folders are per
  // process and each test makes only those it needs.
  static void SetUpTestSuite() {
    dir_ = fs::path(RECAP_BINARY_DIR) / "tests" / "reports" /
           ("sections-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  // Runs `recap ARGS` and fails the test on a non-zero exit status.
  static void Recap(const std::string& args) {
    const std::string cmd = std::string(RECAP_BINARY) + " " + args + " 2>&1";
    int status = 0;
    const std::string out = RunCommand(cmd, &status);
    ASSERT_EQ(status, 0) << cmd << "\n" << out;
  }

  // The result folder `name`, made on first use.
  static fs::path Result(const std::string& name) {
    const fs::path out = dir_ / name;
    if (fs::exists(out)) return out;
    if (name == "tune") {
      Recap("tune " + kScenario + " --max-evals 8 --quiet --out " + out.string());
    } else if (name == "tune-bounded") {
      // k_h in [1, 3] (the scenario's own is 10): the optimum is the upper bound; the peak
      // force of every such run (3.04 N, the first impact's) is within 1 % of --max-force.
      Recap("tune " + kScenario +
            " --params k_h --bounds k_h=1:3 --max-force 3.05 --max-evals 10 --quiet --out " +
            out.string());
    } else if (name == "landscape") {
      Recap("tune " + kScenario +
            " --landscape theta_h=10:60:3,k_h=5:20:3 --set run.t_max=30 --threads 1 --quiet"
            " --out " +
            out.string());
    } else if (name == "observed") {
      Recap("simulate " + kScenario +
            " --set run.t_max=20 --observe 100 --noise-position 0.001 --noise-angle-deg 0.5"
            " --quiet --out " +
            out.string());
    } else if (name == "estimate") {
      const fs::path log = Result("observed") / "observations.csv";
      Recap("estimate " + log.string() + " --out " + out.string() + " > /dev/null");
    } else if (name == "montecarlo") {
      const fs::path study = dir_ / "small.study.toml";
      std::ofstream(study)
          << "[study]\nscenario = \"" << kScenario
          << "\"\nsamples = 8\nseed = 7\nset = [\"run.t_max=15\"]\n\n"
             "[distributions]\n"
             "\"control.theta_h_deg\" = { dist = \"uniform\", min = 6.0, max = 40.0 }\n"
             "\"control.k_h\" = { dist = \"uniform\", min = 3.0, max = 20.0 }\n"
             "\"target.mass\" = { dist = \"normal\", mean = 50.0, sd = 5.0 }\n";
      Recap("montecarlo " + study.string() + " --threads 1 --quiet --error-estimate 2 --out " +
            out.string());
    } else {
      ADD_FAILURE() << "no recipe for " << name;
    }
    return out;
  }

  // The report of one result folder (`recap report FOLDER`: FOLDER/report), made once.
  static fs::path Report(const std::string& name) {
    const fs::path folder = Result(name);
    const fs::path report = folder / "report";
    if (!fs::exists(report)) Recap("report " + folder.string() + " --quiet");
    for (const std::string& p : ReportFolderProblems(report)) ADD_FAILURE() << name << ": " << p;
    return report;
  }

  static LatexTable Tex(const fs::path& report, const std::string& name) {
    LatexTable t;
    std::string error;
    EXPECT_TRUE(ParseLatexTable(ReadFile(report / "tables" / (name + ".tex")), &t, &error))
        << name << ": " << error;
    return t;
  }

  // The figure and table files exist and report.html shows the figure inline and links every
  // file of each.
  static void ExpectFiguresAndTables(const fs::path& report,
                                     const std::vector<std::string>& figures,
                                     const std::vector<std::string>& tables) {
    const std::string html = ReadFile(report / "report.html");
    const std::vector<std::string> linked = LinkedFiles(html);
    auto expect = [&](const std::string& rel) {
      EXPECT_TRUE(fs::is_regular_file(report / rel)) << rel;
      EXPECT_NE(std::find(linked.begin(), linked.end(), rel), linked.end())
          << "report.html does not link " << rel;
    };
    for (const std::string& f : figures) {
      for (const char* ext : {".svg", ".png", ".pdf", ".gp", ".dat"}) expect("figures/" + f + ext);
      expect("figures/latex/" + f + ".tex");
      EXPECT_TRUE(fs::is_regular_file(report / "figures" / "latex" / (f + ".pdf"))) << f;
      EXPECT_NE(html.find("<figure id=\"figure-" + f + "\">"), std::string::npos) << f;
    }
    for (const std::string& t : tables) {
      for (const char* ext : {".csv", ".md", ".tex"}) expect("tables/" + t + ext);
      EXPECT_NE(html.find("id=\"table-" + t + "\""), std::string::npos) << t;
    }
  }

  static fs::path dir_;
};

fs::path Sections::dir_;

TEST_F(Sections, TuneReportHasTheConvergenceHistoryAndABeforeAfterTable) {
  const fs::path report = Report("tune");
  ExpectFiguresAndTables(report, {"tune-convergence"}, {"tune-before-after"});

  // The convergence data: one row per evaluation of history.csv, the best so far its
  // running minimum, ending at tune.json's best.
  const CsvTable history = ReadCsvFile(Result("tune") / "history.csv");
  const nlohmann::json tune = Json(Result("tune") / "tune.json");
  const auto blocks = DatBlocks(report / "figures" / "tune-convergence.dat");
  ASSERT_EQ(blocks.size(), 1u);
  const auto& rows = blocks[0];
  ASSERT_EQ(rows.size(), history.rows.size());
  ASSERT_GE(rows.size(), 5u);
  double best = INFINITY;
  for (size_t r = 0; r < rows.size(); ++r) {
    const double objective = history.Number(r, history.Column("objective_s"));
    best = std::min(best, objective);
    EXPECT_EQ(rows[r][0], history.Number(r, history.Column("index")));
    EXPECT_DOUBLE_EQ(rows[r][1], objective) << r;
    EXPECT_DOUBLE_EQ(rows[r][2], best) << r;
  }
  EXPECT_DOUBLE_EQ(best, tune["best"]["objective_s"].get<double>());
  const std::string gp = ReadFile(report / "figures" / "tune-convergence.gp");
  EXPECT_NE(gp.find("best so far"), std::string::npos);
  // A log axis, and the evaluations that did not capture (penalties above t_max) marked
  // apart from the captured ones: column 5 says which, column 6 is the best captured so far.
  EXPECT_NE(gp.find("set logscale y"), std::string::npos);
  double best_captured = INFINITY;
  for (size_t r = 0; r < rows.size(); ++r) {
    const bool captured = history.Text(r, history.Column("outcome")) == "CAPTURED";
    EXPECT_EQ(rows[r][4], captured ? 1.0 : 0.0) << r;
    if (captured) best_captured = std::min(best_captured, rows[r][1]);
    if (std::isfinite(best_captured)) EXPECT_DOUBLE_EQ(rows[r][5], best_captured) << r;
    else EXPECT_TRUE(std::isnan(rows[r][5])) << r;
  }

  // Before (the scenario's own parameters) and after (the tuned ones), from tune.json.
  const LatexTable t = Tex(report, "tune-before-after");
  const int before = t.Column("before"), after = t.Column("after");
  ASSERT_GE(before, 0);
  ASSERT_GE(after, 0);
  const std::vector<std::pair<std::string, std::string>> rows_keys = {
      {"capture time t_c", "capture_time_s"},
      {"objective", "objective_s"},
      {"peak contact force", "peak_contact_force_N"},
      {"peak joint torque", "peak_joint_torque_Nm"},
      {"peak base attitude", "peak_base_attitude_deg"}};
  for (const auto& [label, key] : rows_keys) {
    const auto* row = t.Row(label);
    ASSERT_NE(row, nullptr) << label;
    EXPECT_EQ(CompareNumber(label + " before", (*row)[before], Num(tune["nominal"], key)), "");
    EXPECT_EQ(CompareNumber(label + " after", (*row)[after], Num(tune["best"], key)), "");
  }
  // The parameters by their scenario keys, in every file.
  for (const char* p : {"control.theta_h_deg", "control.k_h"}) {
    const auto* row = t.Row(p);
    ASSERT_NE(row, nullptr) << p;
    EXPECT_EQ(CompareNumber(std::string(p) + " before", (*row)[before],
                            Num(tune["nominal"]["parameters"], p)),
              "");
    EXPECT_EQ(
        CompareNumber(std::string(p) + " after", (*row)[after], Num(tune["best"]["parameters"], p)),
        "");
  }
  ASSERT_NE(t.Row("outcome"), nullptr);
  EXPECT_EQ(UnescapeLatex((*t.Row("outcome"))[after]), tune["best"]["outcome"].get<std::string>());
}

TEST_F(Sections, TunedTomlLoadsAndReproducesTheTunedCaptureTime) {
  const fs::path tune_dir = Result("tune");
  const nlohmann::json tune = Json(tune_dir / "tune.json");
  const std::string toml = ReadFile(tune_dir / "tuned.toml");
  // A header that says how it was made, then the resolved scenario with the tuned values.
  EXPECT_EQ(toml.rfind("# tuned.toml: written by recap", 0), 0u);
  EXPECT_NE(toml.find("# Base scenario: " + kScenario), std::string::npos);
  EXPECT_NE(toml.find("evaluations"), std::string::npos);
  const fs::path replay = dir_ / "tuned-replay";
  Recap("simulate " + (tune_dir / "tuned.toml").string() + " --quiet --out " + replay.string());
  const nlohmann::json s = Json(replay / "summary.json");
  const nlohmann::json& c = s["scenario"]["control"];
  EXPECT_DOUBLE_EQ(c["theta_h_deg"].get<double>(),
                   Num(tune["best"]["parameters"], "control.theta_h_deg"));
  EXPECT_DOUBLE_EQ(c["k_h"].get<double>(), Num(tune["best"]["parameters"], "control.k_h"));
  ASSERT_EQ(s["outcome"], tune["best"]["outcome"]);
  // The metrics have the same names in summary.json and tune.json.
  for (const char* m : {"capture_time_s", "peak_contact_force_N", "peak_joint_torque_Nm",
                        "peak_base_attitude_deg"})
    EXPECT_NEAR(Num(s, m), Num(tune["best"], m), 1e-9) << m;
  EXPECT_TRUE(tune["best"]["captured"].is_boolean());
  EXPECT_EQ(tune["best"]["captured"].get<bool>(), s["outcome"] == "CAPTURED");
}

TEST_F(Sections, TuneWarnsOfSaturatedServosActiveConstraintsAndBoundsOnlyWhenTheyHold) {
  // The unconstrained tuning: its warning of saturation holds exactly when the tuned peak
  // torque reaches tau_max (50 N m in paper-simulation), and it has no constraint.
  const nlohmann::json free_tune = Json(Result("tune") / "tune.json");
  const std::vector<std::string> w = free_tune["warnings"];
  const bool saturated = Num(free_tune["best"], "peak_joint_torque_Nm") >= 50.0 * (1 - 1e-6);
  auto mentions = [](const std::vector<std::string>& ws, const std::string& what) {
    return std::any_of(ws.begin(), ws.end(),
                       [&](const std::string& x) { return x.find(what) != std::string::npos; });
  };
  EXPECT_EQ(mentions(w, "tau_max"), saturated);
  EXPECT_FALSE(mentions(w, "constraint"));

  // k_h in [1, 3] under --max-force 3.05: k_h = 3 on the upper bound, the force constraint
  // active, the servos far from tau_max.
  const nlohmann::json bounded = Json(Result("tune-bounded") / "tune.json");
  const std::vector<std::string> b = bounded["warnings"];
  EXPECT_DOUBLE_EQ(Num(bounded["best"]["parameters"], "control.k_h"), 3.0);
  EXPECT_TRUE(mentions(b, "control.k_h = 3 sits on the upper bound of its box [1, 3]"));
  EXPECT_TRUE(mentions(b, "constraint --max-force 3.05 is active"));
  EXPECT_LT(Num(bounded["best"], "peak_joint_torque_Nm"), 49.0);
  EXPECT_FALSE(mentions(b, "tau_max"));
  // The report shows them.
  const std::string html = ReadFile(Report("tune-bounded") / "report.html");
  EXPECT_NE(html.find("Warning: control.k_h = 3 sits on the upper bound"), std::string::npos);
}

TEST_F(Sections, SimulateTakesTheObservationAngleNoiseInDegreesAndRefusesTheRadianFlag) {
  // --noise-angle-deg 0.5 (the "observed" recipe) is 0.5 deg in the sidecar's radians.
  const nlohmann::json side = Json(Result("observed") / "observations.json");
  EXPECT_DOUBLE_EQ(side["noise"]["angle_rad"].get<double>(), 0.5 * M_PI / 180.0);
  // The old radian flag is refused (exit status 2) with a message naming the new one, and
  // writes nothing.
  const fs::path out = dir_ / "old-flag";
  int status = 0;
  const std::string msg = RunCommand(std::string(RECAP_BINARY) + " simulate " + kScenario +
                                         " --set run.t_max=1 --observe 100 --noise-angle 0.0087 "
                                         "--out " + out.string() + " 2>&1",
                                     &status);
  EXPECT_EQ(status, 2) << msg;
  EXPECT_NE(msg.find("--noise-angle-deg"), std::string::npos) << msg;
  EXPECT_NE(msg.find("radians"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(Sections, LandscapeReportHasTheThetaHByKhHeatMap) {
  const fs::path report = Report("landscape");
  ExpectFiguresAndTables(report, {"tune-landscape"}, {"tune-best"});
  const CsvTable grid = ReadCsvFile(Result("landscape") / "landscape.csv");
  const nlohmann::json tune = Json(Result("landscape") / "tune.json");
  ASSERT_EQ(grid.rows.size(), 9u);

  // The heat map's grid is landscape.csv's: every (θ_h, k_h) with its objective.
  const auto blocks = DatBlocks(report / "figures" / "tune-landscape.dat");
  ASSERT_EQ(blocks.size(), 2u);
  std::map<std::pair<double, double>, double> plotted;
  for (const auto& row : blocks[0]) plotted[{row[0], row[1]}] = row[2];
  ASSERT_EQ(plotted.size(), grid.rows.size());
  for (size_t r = 0; r < grid.rows.size(); ++r) {
    const std::pair<double, double> key{grid.Number(r, grid.Column("control.theta_h_deg")),
                                        grid.Number(r, grid.Column("control.k_h"))};
    ASSERT_TRUE(plotted.count(key)) << key.first << ", " << key.second;
    EXPECT_DOUBLE_EQ(plotted[key], grid.Number(r, grid.Column("objective_s")));
  }
  // The marked point is tune.json's best.
  ASSERT_EQ(blocks[1].size(), 1u);
  EXPECT_DOUBLE_EQ(blocks[1][0][0],
                   tune["best"]["parameters"]["control.theta_h_deg"].get<double>());
  EXPECT_DOUBLE_EQ(blocks[1][0][1], tune["best"]["parameters"]["control.k_h"].get<double>());
  // A heat map: one palette-coloured cell per grid point.
  const std::string gp = ReadFile(report / "figures" / "tune-landscape.gp");
  EXPECT_NE(gp.find("with boxxyerror fc palette"), std::string::npos);
  // The axes name the scenario keys with the schema's units.
  EXPECT_NE(gp.find("control.theta_h_deg [deg]"), std::string::npos);

  // A landscape has no "before": its table is the best grid point.
  const LatexTable t = Tex(report, "tune-best");
  EXPECT_EQ(t.Column("before"), -1);
  const int best = t.Column("best grid point");
  ASSERT_GE(best, 0);
  ASSERT_NE(t.Row("capture time t_c"), nullptr);
  EXPECT_EQ(
      CompareNumber("t_c", (*t.Row("capture time t_c"))[best], Num(tune["best"], "capture_time_s")),
      "");
  ASSERT_NE(t.Row("control.theta_h_deg"), nullptr);
  EXPECT_EQ(CompareNumber("theta_h", (*t.Row("control.theta_h_deg"))[best],
                          Num(tune["best"]["parameters"], "control.theta_h_deg")),
            "");
}

TEST_F(Sections, EstimateReportHasEstimatesAgainstTruthAndResiduals) {
  const fs::path report = Report("estimate");
  ASSERT_TRUE(fs::is_regular_file(Result("estimate") / "residuals.csv"))
      << "recap estimate writes residuals.csv";
  ExpectFiguresAndTables(report, {"estimate-vs-truth", "estimate-residuals"}, {"estimates"});
  const nlohmann::json est = Json(Result("estimate") / "estimate.json");
  const nlohmann::json& params = est["parameters"];

  // The table: estimate, sd, truth and error of every parameter, in the estimator's order.
  const LatexTable t = Tex(report, "estimates");
  ASSERT_EQ(t.rows.size(), params.size());
  const std::vector<std::string> order = est["correlation"]["order"];
  for (size_t i = 0; i < order.size() && i < t.rows.size(); ++i) {
    EXPECT_EQ(UnescapeLatex(t.rows[i][0]), order[i]);
  }
  const std::vector<std::pair<std::string, std::string>> columns = {
      {"estimate", "value"}, {"sd", "sd"}, {"truth", "truth"}, {"error [%]", "error_percent"}};
  for (auto it = params.begin(); it != params.end(); ++it) {
    const auto* row = t.Row(it.key());
    ASSERT_NE(row, nullptr) << it.key();
    EXPECT_EQ(UnescapeLatex((*row)[t.Column("unit")]), it.value()["unit"].get<std::string>());
    for (const auto& [header, key] : columns) {
      const int c = t.Column(header);
      ASSERT_GE(c, 0) << header;
      EXPECT_EQ(CompareNumber(it.key() + " " + header, (*row)[c], Num(it.value(), key)), "");
    }
  }

  // The figure: estimate / truth with sd / truth, one point per parameter with a truth.
  const auto blocks = DatBlocks(report / "figures" / "estimate-vs-truth.dat");
  ASSERT_EQ(blocks.size(), 1u);
  ASSERT_EQ(blocks[0].size(), order.size());
  for (size_t i = 0; i < order.size(); ++i) {
    const auto& p = params[order[i]];
    EXPECT_NEAR(blocks[0][i][1], Num(p, "value") / Num(p, "truth"), 1e-5) << order[i];
    EXPECT_NEAR(blocks[0][i][2], Num(p, "sd") / Num(p, "truth"), 1e-5) << order[i];
  }

  // The residuals: every row of residuals.csv, three normalized channels against t_s.
  const CsvTable residuals = ReadCsvFile(Result("estimate") / "residuals.csv");
  ASSERT_GT(residuals.rows.size(), 100u);
  const auto r = DatBlocks(report / "figures" / "estimate-residuals.dat");
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].size(), residuals.rows.size());
  for (size_t i = 0; i < residuals.rows.size(); i += 97) {
    for (size_t c = 0; c < residuals.header.size(); ++c) {
      EXPECT_NEAR(r[0][i][c], residuals.Number(i, static_cast<int>(c)),
                  1e-5 * (1 + std::fabs(r[0][i][c])));
    }
  }
  const std::string gp = ReadFile(report / "figures" / "estimate-residuals.gp");
  for (const char* col : {"using 1:2", "using 1:3", "using 1:4"}) {
    EXPECT_NE(gp.find(col), std::string::npos) << col;
  }
}

TEST_F(Sections, MonteCarloReportHasSuccessTableCaptureTimeSensitivityAndFailureModes) {
  const fs::path report = Report("montecarlo");
  ExpectFiguresAndTables(
      report,
      {"mc-capture-time", "mc-sensitivity", "mc-capture-time-by-key",
       "mc-map-control-k-h-vs-control-theta-h-deg", "mc-map-control-k-h-vs-target-mass",
       "mc-map-control-theta-h-deg-vs-target-mass"},
      {"mc-success", "mc-capture-time", "mc-sensitivity", "mc-error-estimate"});
  const CsvTable runs = ReadCsvFile(Result("montecarlo") / "runs.csv");
  const nlohmann::json s = Json(Result("montecarlo") / "summary.json");

  // The integration error (--error-estimate 2): error_estimate.json's counts and largest error.
  const nlohmann::json e = Json(Result("montecarlo") / "error_estimate.json");
  const LatexTable error = Tex(report, "mc-error-estimate");
  const auto value = [&](const std::string& label) {
    const auto* row = error.Row(label);
    EXPECT_NE(row, nullptr) << label;
    return row ? (*row)[error.Column("value")] : std::string();
  };
  EXPECT_EQ(CompareNumber("samples", value("samples run again"), 2), "");
  EXPECT_EQ(CompareNumber("same outcome", value("the same outcome"),
                          e["same_outcome"].get<double>()),
            "");
  // The t_c rows' labels hold math ($t_c$), so they are found by their plain ending.
  std::string largest;
  for (const auto& row : error.rows) {
    if (row.size() == 2 && row[0].find("error, max [s]") != std::string::npos) largest = row[1];
  }
  EXPECT_EQ(CompareNumber("max error", largest,
                          e["capture_time_error_s"]["max"].is_number()
                              ? e["capture_time_error_s"]["max"].get<double>()
                              : NAN),
            "");
  ASSERT_EQ(runs.rows.size(), 8u);
  std::map<std::string, int> counted;
  std::vector<double> captured;
  for (size_t r = 0; r < runs.rows.size(); ++r) {
    const std::string o = runs.Text(r, runs.Column("outcome"));
    ++counted[o];
    if (o == "CAPTURED") captured.push_back(runs.Number(r, runs.Column("capture_time_s")));
  }
  // The study is made to have both captures and failures.
  ASSERT_GE(captured.size(), 2u);
  ASSERT_LT(captured.size(), runs.rows.size());

  // Success table and failure modes: every outcome, its count and share.
  const LatexTable success = Tex(report, "mc-success");
  for (const char* o : {"CAPTURED", "ESCAPED", "TIMEOUT", "FAULT", "INVALID"}) {
    const auto* row = success.Row(o);
    ASSERT_NE(row, nullptr) << o;
    EXPECT_EQ(CompareNumber(std::string(o) + " runs", (*row)[success.Column("runs")], counted[o]),
              "");
    EXPECT_EQ(CompareNumber(std::string(o) + " runs (summary.json)", (*row)[success.Column("runs")],
                            s["outcomes"][o].get<double>()),
              "");
    EXPECT_EQ(CompareNumber(std::string(o) + " share", (*row)[success.Column("share [%]")],
                            100.0 * counted[o] / runs.rows.size()),
              "");
  }
  const std::string html = ReadFile(report / "report.html");
  EXPECT_NE(html.find("Wilson 95%"), std::string::npos);

  // Capture-time statistics: summary.json's.
  const LatexTable tc = Tex(report, "mc-capture-time");
  ASSERT_EQ(tc.rows.size(), 1u);
  for (const char* stat : {"mean", "min", "median", "p90", "p99", "max"}) {
    const int c = tc.Column(std::string(stat) + " [s]");
    ASSERT_GE(c, 0) << stat;
    EXPECT_EQ(CompareNumber(stat, tc.rows[0][c], Num(s["capture_time_s"], stat)), "");
  }

  // Histogram and CDF of t_c: the histogram counts every captured run once; the CDF steps
  // through the sorted capture times up to the captured fraction of all runs.
  const auto blocks = DatBlocks(report / "figures" / "mc-capture-time.dat");
  ASSERT_EQ(blocks.size(), 2u);
  double in_bins = 0;
  for (const auto& row : blocks[0]) in_bins += row[1];
  EXPECT_EQ(in_bins, static_cast<double>(captured.size()));
  std::sort(captured.begin(), captured.end());
  ASSERT_EQ(blocks[1].size(), captured.size() + 1);
  EXPECT_DOUBLE_EQ(blocks[1][0][0], captured[0]);  // the step up from 0
  EXPECT_EQ(blocks[1][0][1], 0.0);
  for (size_t i = 0; i < captured.size(); ++i) {
    EXPECT_DOUBLE_EQ(blocks[1][i + 1][0], captured[i]);
    EXPECT_DOUBLE_EQ(blocks[1][i + 1][1], (i + 1.0) / runs.rows.size());
  }
  const std::string gp = ReadFile(report / "figures" / "mc-capture-time.gp");
  EXPECT_NE(gp.find("histogram"), std::string::npos);
  EXPECT_NE(gp.find("CDF"), std::string::npos);

  // Sensitivity: summary.json's correlations, and the bars named by the keys as written
  // (not gnuplot's enhanced text, which would turn theta_h_deg into theta subscript h).
  const LatexTable sens = Tex(report, "mc-sensitivity");
  ASSERT_EQ(sens.rows.size(), s["correlations"].size());
  for (const auto& c : s["correlations"]) {
    const auto* row = sens.Row(c["key"].get<std::string>());
    ASSERT_NE(row, nullptr) << c["key"];
    EXPECT_EQ(
        CompareNumber("rho t_c", (*row)[sens.Column("rho(t_c)")], Num(c, "with_capture_time")),
        "");
    EXPECT_EQ(CompareNumber("rho success", (*row)[sens.Column("rho(success)")],
                            Num(c, "with_success")),
              "");
  }
  const std::string svg = ReadFile(report / "figures" / "mc-sensitivity.svg");
  for (const char* key : {"control.theta_h_deg", "control.k_h", "target.mass"}) {
    EXPECT_NE(svg.find(key), std::string::npos) << key;
  }
}

TEST_F(Sections, MonteCarloOutcomeMapsPlaceEveryRunAtItsSampledValues) {
  const fs::path report = Report("montecarlo");
  const CsvTable runs = ReadCsvFile(Result("montecarlo") / "runs.csv");
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"control.k_h", "control.theta_h_deg"},
      {"control.k_h", "target.mass"},
      {"control.theta_h_deg", "target.mass"}};
  for (const auto& [kx, ky] : pairs) {
    auto slug = [](std::string k) {
      for (char& c : k) c = std::isalnum(static_cast<unsigned char>(c)) ? c : '-';
      return k;
    };
    const fs::path dat = report / "figures" / ("mc-map-" + slug(kx) + "-vs-" + slug(ky) + ".dat");
    // The header names the outcome of each index block, in order.
    std::string header;
    std::getline(*std::make_unique<std::istringstream>(ReadFile(dat)), header);
    const std::string order = header.substr(header.find("in the order:") + 13);
    std::vector<std::string> outcomes;
    std::istringstream o(order);
    for (std::string w; o >> w;) outcomes.push_back(w);
    const auto blocks = DatBlocks(dat);
    ASSERT_EQ(blocks.size(), outcomes.size()) << dat;
    // Every run once, in the block of its outcome, at its values of the two keys.
    size_t points = 0;
    for (size_t b = 0; b < blocks.size(); ++b) {
      for (const auto& row : blocks[b]) {
        ++points;
        const size_t sample = static_cast<size_t>(row[2]);
        size_t r = 0;
        while (r < runs.rows.size() && runs.Number(r, runs.Column("sample")) != sample) ++r;
        ASSERT_LT(r, runs.rows.size()) << "sample " << sample;
        EXPECT_EQ(runs.Text(r, runs.Column("outcome")), outcomes[b]) << sample;
        EXPECT_DOUBLE_EQ(row[0], runs.Number(r, runs.Column(kx))) << sample;
        EXPECT_DOUBLE_EQ(row[1], runs.Number(r, runs.Column(ky))) << sample;
      }
    }
    EXPECT_EQ(points, runs.rows.size()) << dat;
    EXPECT_GE(outcomes.size(), 2u) << "the study has captures and failures";
  }
  // t_c against each key: one row per captured run, its t_c and its three sampled values.
  const auto by_key = DatBlocks(report / "figures" / "mc-capture-time-by-key.dat");
  ASSERT_EQ(by_key.size(), 1u);
  size_t captured = 0;
  for (size_t r = 0; r < runs.rows.size(); ++r) {
    if (runs.Text(r, runs.Column("outcome")) == "CAPTURED") ++captured;
  }
  ASSERT_EQ(by_key[0].size(), captured);
  for (const auto& row : by_key[0]) {
    size_t r = 0;
    while (runs.Number(r, runs.Column("sample")) != row[1]) ++r;
    EXPECT_DOUBLE_EQ(row[0], runs.Number(r, runs.Column("capture_time_s")));
    EXPECT_DOUBLE_EQ(row[2], runs.Number(r, runs.Column("control.k_h")));
    EXPECT_DOUBLE_EQ(row[3], runs.Number(r, runs.Column("control.theta_h_deg")));
    EXPECT_DOUBLE_EQ(row[4], runs.Number(r, runs.Column("target.mass")));
  }
}

TEST_F(Sections, OneReportOfEveryKindIsWellFormedWithDistinctNames) {
  // A trailing slash, as shell completion writes it, must not lose the folder's name.
  const fs::path out = dir_ / "combined";
  Recap("report " + Result("observed").string() + " " + Result("estimate").string() + "/ " +
        Result("tune").string() + " " + Result("landscape").string() + " " +
        Result("montecarlo").string() + " --quiet --out " + out.string());
  for (const std::string& p : ReportFolderProblems(out)) ADD_FAILURE() << p;
  ExpectFiguresAndTables(
      out,
      {"observed-fig8-snapshots", "observed-fig9-time-histories", "observed-fig10-momentum",
       "observed-fig14-joints-and-motion", "montecarlo-mc-capture-time-by-key",
       "montecarlo-mc-map-control-k-h-vs-target-mass",
       "estimate-estimate-vs-truth", "estimate-estimate-residuals", "tune-tune-convergence",
       "landscape-tune-landscape", "montecarlo-mc-capture-time", "montecarlo-mc-sensitivity"},
      {"observed-summary", "observed-impacts", "estimate-estimates", "tune-tune-before-after",
       "landscape-tune-best", "montecarlo-mc-success", "montecarlo-mc-capture-time",
       "montecarlo-mc-sensitivity"});
  const std::string html = ReadFile(out / "report.html");
  for (const char* title : {"<h2>Estimation estimate</h2>", "<h2>Tuning tune</h2>",
                            "<h2>Tuning landscape</h2>", "<h2>Monte-Carlo montecarlo</h2>"}) {
    EXPECT_NE(html.find(title), std::string::npos) << title;
  }
  // Ids are unique across the sections (figures' inline SVG ids included).
  std::map<std::string, int> ids;
  for (size_t p = 0; (p = html.find(" id=", p)) != std::string::npos; ++p) {
    const char q = html[p + 4];
    const size_t end = html.find(q, p + 5);
    ++ids[html.substr(p + 5, end - p - 5)];
  }
  for (const auto& [id, n] : ids) EXPECT_EQ(n, 1) << "id " << id << " appears " << n << " times";
  // One LaTeX document with every table and figure of every kind compiles, nothing too wide.
  const std::string tex = ReadFile(out / "report.tex");
  for (const auto& e : fs::directory_iterator(out / "tables")) {
    if (e.path().extension() == ".tex") {
      EXPECT_NE(tex.find("\\input{tables/" + e.path().filename().string() + "}"),
                std::string::npos)
          << e.path();
    }
  }
  for (const auto& e : fs::directory_iterator(out / "figures" / "latex")) {
    if (e.path().extension() == ".tex") {
      EXPECT_NE(tex.find("\\input{figures/latex/" + e.path().filename().string() + "}"),
                std::string::npos)
          << e.path();
    }
  }
  if (!PdflatexAvailable()) {
    GTEST_SKIP() << "pdflatex not found: scripts/install-deps --with-latex installs it";
  }
  for (const std::string& p : PdflatexProblems(out)) ADD_FAILURE() << p;
}

}  // namespace
