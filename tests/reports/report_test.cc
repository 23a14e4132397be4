// A report from a short paper-simulation run (t_max = 8 s) made through the library.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "recap/planner/output.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "recap/reports/report.h"

namespace fs = std::filesystem;

namespace {

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path MakeShortRun() {
  const fs::path dir = fs::path(RECAP_BINARY_DIR) / "tests" / "reports" / "short-run";
  auto doc = recap::planner::ScenarioDocument::FromFile(std::string(RECAP_SOURCE_DIR) +
                                                        "/scenarios/paper-simulation.toml");
  doc.Set("run.t_max=8");
  const auto scenario = doc.Build();
  const auto result = recap::planner::Simulate(scenario);
  recap::planner::ResultDirectory out(dir, true);
  recap::planner::WriteFileAtomically(out.Path("summary.json"),
                                      recap::planner::SummaryJson(result, doc.ToJson()).dump(2));
  recap::planner::WriteFileAtomically(out.Path("timeseries.csv"),
                                      recap::planner::TimeseriesCsv(result, scenario));
  recap::planner::WriteFileAtomically(out.Path("events.csv"), recap::planner::EventsCsv(result));
  recap::planner::WriteFileAtomically(out.Path("scenario.toml"), doc.ToToml());
  out.Commit();
  return dir;
}

TEST(Report, ShortRunReportHasEveryFileAndLoadsNothingExternal) {
  const fs::path run = MakeShortRun();
  recap::reports::ReportOptions o;
  o.inputs = {run};
  o.out = run / "report";
  o.force = true;
  const auto s = recap::reports::WriteReport(o);
  for (const char* f : {"report.html", "report.md"}) EXPECT_TRUE(fs::exists(o.out / f)) << f;
  for (const char* f : {"fig8-snapshots", "fig9-time-histories", "fig10-momentum"}) {
    for (const char* ext : {".svg", ".png", ".gp", ".dat"}) {
      EXPECT_TRUE(fs::exists(o.out / "figures" / (std::string(f) + ext))) << f << ext;
    }
  }
  for (const char* ext : {".csv", ".md", ".tex"}) {
    EXPECT_TRUE(fs::exists(o.out / "tables" / (std::string("summary") + ext)));
  }
  const std::string html = Read(o.out / "report.html");
  EXPECT_EQ(html.find("http:"), std::string::npos);
  EXPECT_EQ(html.find("https:"), std::string::npos);
  EXPECT_EQ(html.find(" src="), std::string::npos);
  // Every file the HTML names exists.
  const std::regex href("href=\"([^\"#][^\"]*)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), href); it != std::sregex_iterator();
       ++it) {
    EXPECT_TRUE(fs::exists(o.out / (*it)[1].str())) << (*it)[1].str();
  }
  // The LaTeX table has booktabs rules and balanced environments.
  const std::string tex = Read(o.out / "tables" / "summary.tex");
  for (const char* rule : {"\\toprule", "\\midrule", "\\bottomrule"}) {
    EXPECT_NE(tex.find(rule), std::string::npos) << rule;
  }
  const auto count = [&](const std::string& what) {
    size_t n = 0;
    for (size_t p = 0; (p = tex.find(what, p)) != std::string::npos; ++p) ++n;
    return n;
  };
  EXPECT_EQ(count("\\begin{"), count("\\end{"));
}

}  // namespace
