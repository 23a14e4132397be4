// Bad scenario files: every bad input gets a message that names the key, the value, the
// allowed range and the line and column where it was written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "recap/planner/scenario_io.h"
#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using namespace testing_support;
using ::testing::HasSubstr;

// --- bad input files ------------------------------------------------------------------

// A scenario file built key by key (the minimal valid scenario), so that a test can change
// one line and know which line it is.
class ScenarioText {
 public:
  ScenarioText() {
    for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
             {"chaser.base_mass", "10.0"},
             {"chaser.base_inertia", "1.0"},
             {"chaser.mount", "[0.2, 0.1]"},
             {"chaser.tip_radius", "0.05"},
             {"chaser.arm1_joints_deg", "[30.0]"},
             {"chaser.arm2_joints_deg", "[-30.0]"},
             {"chaser.links.length", "[0.5]"},
             {"chaser.links.com", "[0.25]"},
             {"chaser.links.mass", "[1.0]"},
             {"chaser.links.inertia", "[0.02]"},
             {"target.mass", "2.0"},
             {"target.inertia", "0.04"},
             {"target.radius", "0.1"},
             {"contact.stiffness", "900.0"},
             {"contact.damping", "6.0"},
             {"contact.friction", "0.1"},
         }) {
      Set(key, value);
    }
  }
  // value "" removes the key.
  void Set(const std::string& key, const std::string& value) {
    for (auto it = lines_.begin(); it != lines_.end(); ++it) {
      if (it->first == key) {
        if (value.empty()) {
          lines_.erase(it);
        } else {
          it->second = value;
        }
        return;
      }
    }
    if (!value.empty()) lines_.emplace_back(key, value);
  }
  // One [table] per key prefix, in order of first appearance.
  std::string Text(std::map<std::string, int>* line_of = nullptr) const {
    std::vector<std::string> tables;
    for (const auto& [key, value] : lines_) {
      const std::string t = key.substr(0, key.rfind('.'));
      if (std::find(tables.begin(), tables.end(), t) == tables.end()) tables.push_back(t);
    }
    std::string out;
    int line = 0;
    for (const std::string& t : tables) {
      out += "[" + t + "]\n";
      ++line;
      for (const auto& [key, value] : lines_) {
        if (key.substr(0, key.rfind('.')) != t) continue;
        out += key.substr(key.rfind('.') + 1) + " = " + value + "\n";
        ++line;
        if (line_of) (*line_of)[key] = line;
      }
    }
    return out;
  }

 private:
  std::vector<std::pair<std::string, std::string>> lines_;
};

TEST(ScenarioTextTest, TheBaseTextIsValid) {
  EXPECT_NO_THROW(ScenarioDocument::FromString(ScenarioText().Text(), "base.toml").Build());
}

struct BadInput {
  const char* name;
  std::vector<std::pair<std::string, std::string>> changes;  // key, value ("" removes)
  std::vector<std::string> fragments;                        // all in the message
  std::string located_at = "";  // the message starts with bad.toml:<line of this key>:
};

class BadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputTest, IsRejectedWithAHelpfulMessage) {
  const BadInput& bad = GetParam();
  ScenarioText text;
  for (const auto& [key, value] : bad.changes) text.Set(key, value);
  std::map<std::string, int> line_of;
  const std::string toml = text.Text(&line_of);
  SCOPED_TRACE(toml);
  const auto e = ErrorOf([&] { ScenarioDocument::FromString(toml, "bad.toml").Build(); });
  ASSERT_TRUE(e);
  for (const std::string& fragment : bad.fragments) EXPECT_THAT(e->what(), HasSubstr(fragment));
  EXPECT_EQ(e->source(), "bad.toml");
  if (!bad.located_at.empty()) {
    ASSERT_TRUE(line_of.count(bad.located_at)) << bad.located_at;
    EXPECT_EQ(e->line(), line_of[bad.located_at]);
    EXPECT_THAT(e->what(),
                ::testing::StartsWith("bad.toml:" + std::to_string(line_of[bad.located_at]) + ":"));
  }
}

INSTANTIATE_TEST_SUITE_P(
    ScenarioFiles, BadInputTest,
    ::testing::Values(
        BadInput{"MisspelledKey",
                 {{"target.mas", "2.0"}},
                 {"unknown key 'target.mas' (did you mean 'target.mass'?)"},
                 "target.mas"},
        BadInput{"MisspelledTable",
                 {{"targt.spin_deg_s", "5.0"}},
                 {"unknown key 'targt.spin_deg_s' (did you mean 'target.spin_deg_s'?)"}},
        BadInput{"KeyWithoutUnitSuffix",
                 {{"control.theta_h", "30.0"}},
                 {"unknown key 'control.theta_h' (did you mean 'control.theta_h_deg'?)"},
                 "control.theta_h"},
        BadInput{"KeyInTheWrongTable",
                 {{"control.kp", "100.0"}},
                 {"unknown key 'control.kp' (did you mean 'chaser.servo.kp'?)"}},
        BadInput{"NegativeMass",
                 {{"target.mass", "-50"}},
                 {":8: target.mass = -50 is out of range: allowed > 0 [kg]"},
                 "target.mass"},
        BadInput{"StringForNumber",
                 {{"target.radius", "\"big\""}},
                 {"target.radius = \"big\" is a string: expected a number [m]"},
                 "target.radius"},
        BadInput{"FractionForInteger",
                 {{"capture.chatter_events", "2.5"}},
                 {"capture.chatter_events = 2.5 must be an integer"},
                 "capture.chatter_events"},
        BadInput{"IntegerOutOfRange",
                 {{"integrator.max_order", "6"}},
                 {"integrator.max_order = 6 is out of range: allowed >= 1 and <= 5"},
                 "integrator.max_order"},
        BadInput{"MissingRequiredKey",
                 {{"target.mass", ""}},
                 {"bad.toml: missing required key 'target.mass' (mass m_t of the disc"}},
        BadInput{"NotANumber",
                 {{"contact.stiffness", "nan"}},
                 {"contact.stiffness = nan is not a finite number"},
                 "contact.stiffness"},
        BadInput{"Infinity",
                 {{"run.t_max", "inf"}},
                 {"run.t_max = inf is not a finite number"},
                 "run.t_max"},
        BadInput{"PairOfThree",
                 {{"chaser.mount", "[0.2, 0.1, 0.0]"}},
                 {"chaser.mount = [0.2, 0.1, 0] has 3 entries: expected an array of 2 numbers "
                  "[m]"},
                 "chaser.mount"},
        BadInput{"LinkArraysOfDifferentLengths",
                 {{"chaser.links.mass", "[1.0, 2.0]"}},
                 {"chaser.links.mass has 2 entries but chaser.links.length has 1"},
                 "chaser.links.mass"},
        BadInput{"JointAnglesForTheWrongNumberOfLinks",
                 {{"chaser.arm2_joints_deg", "[-30.0, 10.0]"}},
                 {"chaser.arm2_joints_deg has 2 entries but arm 2 has 1 links"},
                 "chaser.arm2_joints_deg"},
        BadInput{"EightLinks",
                 {{"chaser.links.length", "[0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]"}},
                 {"has 8 entries: expected an array of 1 to 7 numbers, one per link [m]"},
                 "chaser.links.length"},
        BadInput{"MisspelledContactModel",
                 {{"contact.model", "\"hunt-crosley\""}},
                 {"contact.model = \"hunt-crosley\" is not allowed: expected one of "
                  "\"spring-damper\", \"hunt-crossley\" (did you mean \"hunt-crossley\"?)"},
                 "contact.model"},
        BadInput{"UnknownIntegrator",
                 {{"integrator.name", "\"euler\""}},
                 {"expected one of \"cvode\", \"arkode-erk\", \"rk4\""},
                 "integrator.name"},
        BadInput{"NumberForBool",
                 {{"control.momentum_compensation", "1"}},
                 {"control.momentum_compensation = 1 is an integer: expected true or false"},
                 "control.momentum_compensation"},
        BadInput{"ZeroHandPathAngle",
                 {{"control.theta_h_deg", "0"}},
                 {"control.theta_h_deg = 0 is out of range: allowed > 0 and <= 90 [deg]"},
                 "control.theta_h_deg"},
        BadInput{"SpeedGainBelowOne",
                 {{"control.k_h", "0.5"}},
                 {"control.k_h = 0.5 is out of range: allowed >= 1"},
                 "control.k_h"},
        BadInput{"RelativeToleranceOfOne",
                 {{"integrator.rtol", "1.0"}},
                 {"integrator.rtol = 1 is out of range: allowed > 0 and < 1"},
                 "integrator.rtol"},
        BadInput{"CentreOfMassBeyondTheLink",
                 {{"chaser.links.com", "[0.6]"}},
                 {"chaser.links.com[0] = 0.6 is out of range: allowed <= "
                  "chaser.links.length[0] = 0.5 [m]"},
                 "chaser.links.com"},
        BadInput{"StringInANumberArray",
                 {{"chaser.links.inertia", "[\"a\"]"}},
                 {"chaser.links.inertia[0] = \"a\" is a string: expected a number [kg m^2]"},
                 "chaser.links.inertia"},
        BadInput{"NegativeArrayElement",
                 {{"chaser.links.length", "[0.5, 0.4]"},
                  {"chaser.links.com", "[0.25, 0.2]"},
                  {"chaser.links.mass", "[1.0, -1.0]"},
                  {"chaser.links.inertia", "[0.02, 0.01]"},
                  {"chaser.arm1_joints_deg", "[30.0, 0.0]"},
                  {"chaser.arm2_joints_deg", "[-30.0, 0.0]"}},
                 {"chaser.links.mass[1] = -1 is out of range: allowed > 0 [kg]"},
                 "chaser.links.mass"},
        BadInput{"ScalarForArray",
                 {{"target.velocity", "0.1"}},
                 {"target.velocity = 0.1 is a floating-point number: expected an array of 2 "
                  "numbers [m/s]"},
                 "target.velocity"},
        BadInput{
            "EmptyName", {{"scenario.name", "\"\""}}, {"scenario.name is empty"}, "scenario.name"},
        BadInput{"NoiseWithContinuousControl",
                 {{"control.noise_position", "0.001"}},
                 {"need sampled control: set control.rate_hz > 0"},
                 "control.noise_position"},
        BadInput{"JointAngleOutOfRange",
                 {{"chaser.arm1_joints_deg", "[270.0]"}},
                 {"chaser.arm1_joints_deg[0] = 270 is out of range: allowed >= -180 and <= 180 "
                  "[deg]"},
                 "chaser.arm1_joints_deg"},
        BadInput{"SeveralProblemsAreAllListed",
                 {{"target.mass", "-1.0"}, {"contact.friction", "-0.1"}},
                 {"target.mass = -1 is out of range",
                  "\nbad.toml:", "contact.friction = -0.1 is out of range: allowed >= 0"},
                 "target.mass"}),
    [](const ::testing::TestParamInfo<BadInput>& info) { return std::string(info.param.name); });

TEST(ScenarioFileErrorsTest, SyntaxErrorsCarryLineAndColumn) {
  const auto e = ErrorOf(
      [] { ScenarioDocument::FromString("[target]\nmass = 50\nradius = = 1\n", "s.toml"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("s.toml:3:"));
  EXPECT_THAT(e->what(), HasSubstr("TOML syntax error"));
  EXPECT_EQ(e->line(), 3);
  EXPECT_GT(e->column(), 0);
}

TEST(ScenarioFileErrorsTest, SectionsMustBeTables) {
  const std::string base = ReadText(SourcePath("tests/planner/data/minimal.toml"));
  auto e = ErrorOf([&] { ScenarioDocument::FromString("run = 5\n" + base, "t.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("t.toml:1:1: run must be a table"));
  e = ErrorOf([&] {
    ScenarioDocument::FromString(base + "[[chaser.servo]]\nkp = 1.0\n", "t.toml").Build();
  });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("chaser.servo must be a table"));
}

TEST(ScenarioFileErrorsTest, MissingFileIsNamed) {
  const auto e = ErrorOf([] { ScenarioDocument::FromFile("/nonexistent/scenario.toml"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("cannot open scenario file '/nonexistent/scenario.toml'"));
}

}  // namespace
}  // namespace recap::planner
