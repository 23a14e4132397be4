// Bad input, table-driven: each case writes its files into a fresh folder, runs the real
// `recap` there and checks the three promises of docs/reliability.md: exit status 2, a message
// that names what is wrong (the key, line, value or allowed range), and no file created or
// changed (the folder's snapshot before and after are equal).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "recap_process.h"

namespace recap::reliability {
namespace {

using ::testing::HasSubstr;

const std::string& PaperText() {
  static const std::string text = ReadFile(RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml");
  return text;
}

// The paper's scenario with the first occurrence of `from` replaced by `to`.
std::string Paper(const std::string& from, const std::string& to) {
  std::string text = PaperText();
  const size_t at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("not in paper-simulation.toml: " + from);
  return text.replace(at, from.size(), to);
}

const char* const kLogHeader =
    "t_s,target_x_m,target_y_m,target_attitude_rad,tip_1_x_m,tip_1_y_m,link_1_angle_rad,"
    "tip_2_x_m,tip_2_y_m,link_2_angle_rad\n";
std::string LogRow(double t, double x = 0.02, double attitude = 0.1, double tip = -0.45,
                   double link = 0.0) {
  return std::to_string(t) + "," + std::to_string(x) + ",0.0," + std::to_string(attitude) + "," +
         std::to_string(tip) + ",0.0," + std::to_string(link) + ",0.45,0.0,3.14\n";
}
std::string Log(const std::vector<std::string>& rows) {
  std::string text = kLogHeader;
  for (const std::string& row : rows) text += row;
  return text;
}

std::string Study(const std::string& body) {
  return "[study]\nscenario = \"s.toml\"\nsamples = 4\nseed = 1\n" + body;
}

struct BadInput {
  std::string name;
  std::vector<std::pair<std::string, std::string>> files;  // written into the case's folder
  std::vector<std::string> args;  // "{paper}" is scenarios/paper-simulation.toml
  std::string fragment;           // must appear in stderr
  int status = 2;
};

void PrintTo(const BadInput& c, std::ostream* os) { *os << c.name; }

std::vector<BadInput> Cases() {
  const std::string study_scenario = PaperText();
  return {
      // --- scenario files: syntax
      {"UnclosedTableHeader", {{"a.toml", "[target\nmass = 1\n"}}, {"simulate", "a.toml"},
       "a.toml:1:"},
      // A header whose first character cannot start a key: toml++ 3.3 asserts on it in builds
      // with its assertions on; Debian's library reports it (tests/fuzz_corpus too).
      {"TableHeaderWithoutKey", {{"a.toml", "[target]\nmass = 50.0\n[ #]\n"}},
       {"simulate", "a.toml"}, "a.toml:3:3: TOML syntax error"},
      {"MissingValue", {{"a.toml", Paper("mass = 50.0", "mass =")}}, {"simulate", "a.toml"},
       "TOML syntax error"},
      {"DuplicateKey", {{"a.toml", Paper("mass = 50.0", "mass = 50.0\nmass = 51.0")}},
       {"simulate", "a.toml"}, "a.toml:"},
      {"BinaryGarbage", {{"a.toml", std::string("\x00\xff\xfe[[\x01", 6)}},
       {"simulate", "a.toml"}, "a.toml"},
      {"UnterminatedString", {{"a.toml", Paper("\"spring-damper\"", "\"spring-damper")}},
       {"simulate", "a.toml"}, "TOML syntax error"},
      // --- scenario files: keys
      {"UnknownKeySuggestsNearest", {{"a.toml", Paper("mass = 50.0", "mas = 50.0")}},
       {"simulate", "a.toml"}, "did you mean 'target.mass'"},
      {"UnknownTable", {{"a.toml", Paper("[contact]", "[contacts]")}}, {"simulate", "a.toml"},
       "contacts"},
      {"MissingRequiredKey", {{"a.toml", Paper("mass = 50.0 ", "")}}, {"simulate", "a.toml"},
       "missing required key 'target.mass'"},
      {"EmptyFile", {{"a.toml", ""}}, {"simulate", "a.toml"}, "missing required key"},
      // --- scenario files: types
      {"StringForNumber", {{"a.toml", Paper("mass = 50.0", "mass = \"heavy\"")}},
       {"simulate", "a.toml"}, "target.mass"},
      {"ArrayForNumber", {{"a.toml", Paper("radius = 0.35", "radius = [0.35]")}},
       {"simulate", "a.toml"}, "target.radius"},
      {"NumberForString", {{"a.toml", Paper("\"spring-damper\"", "3")}},
       {"simulate", "a.toml"}, "contact.model"},
      {"ShortLinkArray", {{"a.toml", Paper("length = [0.6, 0.5, 0.25]", "length = [0.6, 0.5]")}},
       {"simulate", "a.toml"}, "chaser.links.length"},
      {"ShortJointArray",
       {{"a.toml", Paper("arm1_joints_deg = [60.0, -90.0, -60.0]", "arm1_joints_deg = [60.0]")}},
       {"simulate", "a.toml"}, "chaser.arm1_joints_deg"},
      {"UnknownContactModel", {{"a.toml", Paper("\"spring-damper\"", "\"rubber\"")}},
       {"simulate", "a.toml"}, "rubber"},
      // --- scenario files: values
      {"NegativeMass", {{"a.toml", Paper("mass = 50.0", "mass = -50.0")}},
       {"simulate", "a.toml"}, "allowed > 0"},
      {"NanStiffness", {{"a.toml", Paper("stiffness = 900.0", "stiffness = nan")}},
       {"simulate", "a.toml"}, "not a finite number"},
      {"InfiniteSpin", {{"a.toml", Paper("spin_deg_s = 10.0", "spin_deg_s = inf")}},
       {"simulate", "a.toml"}, "target.spin_deg_s"},
      {"NegativeFriction", {{"a.toml", Paper("friction = 0.1 ", "friction = -0.1 ")}},
       {"simulate", "a.toml"}, "contact.friction"},
      {"ZeroRunTime", {{"a.toml", Paper("t_max = 120.0", "t_max = 0.0")}},
       {"simulate", "a.toml"}, "run.t_max"},
      {"ZeroLinkLength", {{"a.toml", Paper("length = [0.6,", "length = [0.0,")}},
       {"simulate", "a.toml"}, "chaser.links.length"},
      // --- scenario files: geometry
      {"TipsStartInsideTarget", {{"a.toml", Paper("offset = 0.02", "offset = 0.5")}},
       {"simulate", "a.toml"}, "starts inside the target"},
      {"TargetInsideTheTipsLine", {{"a.toml", Paper("radius = 0.35", "radius = 2.0")}},
       {"simulate", "a.toml"}, "inside the target"},
      // --- scenario path
      {"NonexistentScenario", {}, {"simulate", "missing.toml"}, "missing.toml"},
      {"ScenarioIsAFolder", {{"dir.toml/x", ""}}, {"simulate", "dir.toml"}, "dir.toml"},
      // --- --set overrides
      {"SetUnknownKey", {}, {"simulate", "{paper}", "--set", "target.mas=3"},
       "did you mean 'target.mass'"},
      {"SetWithoutEquals", {}, {"simulate", "{paper}", "--set", "target.mass"},
       "expected key=value"},
      {"SetEmptyKey", {}, {"simulate", "{paper}", "--set", "=3"},
       "--set =3: the key before '=' is empty"},
      {"SetUnreadableValue", {}, {"simulate", "{paper}", "--set", "target.mass=abc"},
       "cannot read 'abc'"},
      {"SetNan", {}, {"simulate", "{paper}", "--set", "target.mass=nan"}, "not a finite number"},
      {"SetOutOfRange", {}, {"simulate", "{paper}", "--set", "target.radius=-1"},
       "target.radius = -1 is out of range"},
      {"SetIndexOutOfRange", {}, {"simulate", "{paper}", "--set", "chaser.links.mass[7]=1"},
       "chaser.links.mass"},
      {"SetWrongType", {}, {"simulate", "{paper}", "--set", "integrator.name=3"},
       "integrator.name"},
      // --- command line
      {"UnknownOption", {}, {"simulate", "{paper}", "--bogus"}, "unknown option '--bogus'"},
      {"UnknownCommand", {}, {"simulat", "{paper}"}, "unknown command 'simulat'"},
      {"NoCommand", {}, {}, "a command is required"},
      {"MissingOptionArgument", {}, {"simulate", "{paper}", "--out"}, "--out"},
      {"MissingScenario", {}, {"simulate"}, "SCENARIO is required"},
      {"SampleWithoutStudy", {}, {"simulate", "{paper}", "--sample", "3"},
       "--sample needs --study"},
      {"NegativeObserveRate", {}, {"simulate", "{paper}", "--observe", "-5"}, "--observe"},
      {"OutIsAFile", {{"taken", "keep me\n"}}, {"simulate", "{paper}", "--out", "taken"},
       "'taken' already exists"},
      {"OutExistsWithoutForce", {{"done/summary.json", "{}\n"}},
       {"simulate", "{paper}", "--out", "done"}, "pass --force"},
      // --- study files
      {"StudySyntaxError", {{"s.toml", study_scenario}, {"x.study.toml", "[study\n"}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "x.study.toml:1:"},
      {"StudyMissingScenario",
       {{"x.study.toml", "[study]\nscenario = \"nowhere.toml\"\nsamples = 4\nseed = 1\n"}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "nowhere.toml"},
      {"StudyUnknownKey",
       {{"s.toml", study_scenario}, {"x.study.toml", Study("smaples = 3\n")}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "smaples"},
      {"StudyZeroSamples",
       {{"s.toml", study_scenario},
        {"x.study.toml", "[study]\nscenario = \"s.toml\"\nsamples = 0\n"}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "samples"},
      {"StudyUnknownDistribution",
       {{"s.toml", study_scenario},
        {"x.study.toml",
         Study("[distributions]\n\"target.mass\" = { dist = \"gaussian\", mean = 1, sd = 1 }\n")}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "gaussian"},
      {"StudyDistributionOnUnknownKey",
       {{"s.toml", study_scenario},
        {"x.study.toml",
         Study("[distributions]\n\"target.mas\" = { dist = \"uniform\", min = 1, max = 2 }\n")}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "target.mass"},
      {"StudyUniformMinAboveMax",
       {{"s.toml", study_scenario},
        {"x.study.toml",
         Study("[distributions]\n\"target.mass\" = { dist = \"uniform\", min = 60, max = 40 }\n")}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "target.mass"},
      {"StudyNegativeSd",
       {{"s.toml", study_scenario},
        {"x.study.toml",
         Study("[distributions]\n\"target.mass\" = { dist = \"normal\", mean = 50, sd = -1 }\n")}},
       {"montecarlo", "x.study.toml", "--out", "mc"}, "sd"},
      // --- observation logs
      {"LogMissingColumn",
       {{"obs.csv", "t_s,target_x_m,target_y_m\n0,0,0\n"}}, {"estimate", "obs.csv", "--out", "e"},
       "missing column target_attitude_rad"},
      {"LogTimeGoesBack", {{"obs.csv", Log({LogRow(0.0), LogRow(0.2), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--out", "e"}, "obs.csv:4: column t_s: time 0.1 does not increase"},
      {"LogDuplicatedTime", {{"obs.csv", Log({LogRow(0.0), LogRow(0.1), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--out", "e"}, "obs.csv:4: column t_s: time 0.1 does not increase"},
      // A NaN or empty cell is a tracking dropout (skipped, docs/estimation.md); an infinite
      // one is not a number a tracker writes.
      {"LogInfinity", {{"obs.csv", Log({LogRow(0.0), "0.1,inf,0,0,-0.45,0,0,0.45,0,3.14\n"})}},
       {"estimate", "obs.csv", "--out", "e"},
       "obs.csv:3: column target_x_m: 'inf' is not a finite number"},
      {"LogNotANumber", {{"obs.csv", Log({LogRow(0.0), "0.1,0.02,0,abc,-0.45,0,0,0.45,0,3.14\n"})}},
       {"estimate", "obs.csv", "--out", "e"}, "'abc' is not a finite number"},
      {"LogMissingCell", {{"obs.csv", Log({LogRow(0.0), "0.1,0.02,0\n"})}},
       {"estimate", "obs.csv", "--out", "e"},
       "obs.csv:3: 3 cells, but the header has 10 columns (column target_attitude_rad and after "
       "are missing)"},
      {"LogPositionsInMillimetres",
       {{"obs.csv", Log({LogRow(0.0, 20.0, 0.1, -450.0), LogRow(0.1, 20.0, 0.1, -450.0)})}},
       {"estimate", "obs.csv", "--out", "e"}, "millimetres"},
      {"LogLinkAngleInDegrees",
       {{"obs.csv",
         Log({LogRow(0.0, 0.02, 0.1, -0.45, 90.0), LogRow(0.1, 0.02, 0.1, -0.45, 91.0)})}},
       {"estimate", "obs.csv", "--out", "e"}, "degrees"},
      {"LogBrokenSidecar",
       {{"obs.csv", Log({LogRow(0.0), LogRow(0.1)})}, {"obs.json", "{\"rate_hz\": "}},
       {"estimate", "obs.csv", "--out", "e"}, "obs.json"},
      {"LogNonexistent", {}, {"estimate", "nothing.csv", "--out", "e"}, "nothing.csv"},
      {"EstimateUnknownParameter", {{"obs.csv", Log({LogRow(0.0), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--estimate", "mass,colour", "--out", "e"}, "colour"},
      // Numbers on the command line: the bound in words, never DBL_MAX in full; a negative
      // loss scale crashed the fit (NaN residuals) before it was checked.
      {"EstimateNegativeLossScale", {{"obs.csv", Log({LogRow(0.0), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--loss-scale", "-1", "--out", "e"},
       "--loss-scale: must be a finite number > 0, got '-1'"},
      // Angles the user types are in degrees: the old radian flag is refused, not reread.
      {"EstimateSigmaAngleInRadiansRefused", {{"obs.csv", Log({LogRow(0.0), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--sigma-angle", "0.0087", "--out", "e"},
       "use --sigma-angle-deg"},
      {"EstimateNegativeSigma", {{"obs.csv", Log({LogRow(0.0), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--sigma-position", "-0.001", "--out", "e"},
       "--sigma-position: must be a finite number > 0"},
      {"EstimateNegativeFriction", {{"obs.csv", Log({LogRow(0.0), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--estimate", "mass", "--friction", "-5", "--out", "e"},
       "--friction: must be a finite number >= 0, got '-5'"},
      {"EstimateNanRadius", {{"obs.csv", Log({LogRow(0.0), LogRow(0.1)})}},
       {"estimate", "obs.csv", "--target-radius", "nan", "--out", "e"},
       "--target-radius: must be a finite number > 0, got 'nan'"},
      {"SimulateNegativeObserveRate", {}, {"simulate", "{paper}", "--observe", "-5", "--out", "s"},
       "--observe: must be a finite number > 0, got '-5'"},
      // --- tune arguments
      {"TuneUnknownParameter", {}, {"tune", "{paper}", "--params", "theta_q", "--out", "t"},
       "theta_q"},
      {"TuneUnknownAlgorithm", {}, {"tune", "{paper}", "--algorithm", "simplexx", "--out", "t"},
       "simplexx"},
      {"TuneBoundsOutsideTheSchemasRange", {},
       {"tune", "{paper}", "--bounds", "theta_h=0:95", "--out", "t"}, "control.theta_h_deg"},
      {"TuneKeyWithoutATuningRange", {},
       {"tune", "{paper}", "--params", "control.v_max", "--out", "t"},
       "--bounds control.v_max=LOW:HIGH"},
      {"TuneRobustWithoutAStudy", {}, {"tune", "{paper}", "--robust", "3", "--out", "t"},
       "--study FILE.study.toml"},
      {"TuneSpreadWithoutSamples", {}, {"tune", "{paper}", "--spread", "mass=0.1", "--out", "t"},
       "--spread needs --robust N"},
      // The option is named once, with the item it cannot read.
      {"TuneSpreadUnknownName", {},
       {"tune", "{paper}", "--robust", "3", "--spread", "mass=0.1,bogus=2", "--out", "t"},
       "recap: error: --spread 'bogus=2': expected NAME=VALUE with NAME mass"},
  };
}

class BadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputTest, ExitsTwoNamesTheProblemAndWritesNothing) {
  const BadInput& c = GetParam();
  const auto dir = FreshDirectory("bad_input/" + c.name);
  for (const auto& [name, content] : c.files) WriteFile(dir / name, content);
  std::vector<std::string> args = c.args;
  for (std::string& arg : args) {
    if (arg == "{paper}") arg = RECAP_SOURCE_DIR "/scenarios/paper-simulation.toml";
  }
  const Snapshot before = TakeSnapshot(dir);
  const Outcome run = RunRecap(args, dir);
  EXPECT_EQ(run.status, c.status) << run.err;
  EXPECT_THAT(run.err, HasSubstr(c.fragment));
  EXPECT_THAT(run.err, HasSubstr("recap: error: "));
  EXPECT_EQ(TakeSnapshot(dir), before) << "a failed command created or changed files";
}

INSTANTIATE_TEST_SUITE_P(Reliability, BadInputTest, ::testing::ValuesIn(Cases()),
                         [](const auto& info) { return info.param.name; });

TEST(BadInputTable, CoversAtLeastFortyInputs) { EXPECT_GE(Cases().size(), 40u); }

}  // namespace
}  // namespace recap::reliability
