// Scenario files: the paper's files equal the scenarios built in code, overrides and
// sampling go through the same checks as files, and a scenario built in code is checked in
// file terms (bad files: scenario_errors_test.cc).
#include "recap/planner/scenario_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "recap/dynamics/kinematics.h"
#include "recap/planner/scenario.h"

#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using namespace testing_support;
using ::testing::HasSubstr;

// --- the paper's scenarios -------------------------------------------------------------

TEST(ScenarioFilesTest, PaperSimulationFileEqualsCode) {
  ExpectSameScenario(PaperSimulationFile().Build(), PaperSimulationScenario());
}

TEST(ScenarioFilesTest, PaperExperimentFileEqualsCode) {
  const ScenarioDocument doc =
      ScenarioDocument::FromFile(SourcePath("scenarios/paper-experiment.toml"));
  ExpectSameScenario(doc.Build(), PaperExperimentScenario());
}

TEST(ScenarioFilesTest, PaperScenariosAndTheirMirrorsAreValid) {
  for (const Scenario& s : {PaperSimulationScenario(), PaperExperimentScenario()}) {
    EXPECT_EQ(s.Validate(), "") << s.name;
    EXPECT_EQ(Mirrored(s).Validate(), "") << s.name;
  }
}

TEST(ScenarioFilesTest, PaperSimulationTipsFaceEachOtherAcrossTheTarget) {
  // MODEL.md 2: with the paper's angles link 3 of arm 1 points along +x and of arm 2 along
  // -x, and the target starts between them, 0.02 m from the midpoint towards arm 2.
  std::array<Eigen::Vector2d, 2> tips;
  const Scenario s = PaperSimulationScenario();
  const Eigen::Vector2d target = TargetStart(s, &tips);
  EXPECT_NEAR(tips[0].y(), tips[1].y(), 1e-12);
  EXPECT_LT(tips[0].x(), target.x());
  EXPECT_LT(target.x(), tips[1].x());
  EXPECT_NEAR(target.x() - 0.5 * (tips[0].x() + tips[1].x()), 0.02, 1e-12);
}

TEST(ScenarioFilesTest, MinimalFileTakesTheScenarioDefaults) {
  // The schema's defaults and scenario.h's in-class defaults describe the same scenario.
  const Scenario s =
      ScenarioDocument::FromFile(SourcePath("tests/planner/data/minimal.toml")).Build();
  const Scenario d;
  EXPECT_EQ(s.name, d.name);
  EXPECT_EQ(s.model.robot.base.size, d.model.robot.base.size);
  EXPECT_EQ(s.initial.base_position, d.initial.base_position);
  EXPECT_EQ(s.initial.base_angle, d.initial.base_angle);
  EXPECT_EQ(s.initial.target_offset, d.initial.target_offset);
  EXPECT_EQ(s.initial.target_lateral, d.initial.target_lateral);
  EXPECT_EQ(s.initial.target_angle, d.initial.target_angle);
  EXPECT_EQ(s.initial.target_velocity, d.initial.target_velocity);
  EXPECT_NEAR(s.initial.target_spin, d.initial.target_spin, 1e-15);
  EXPECT_EQ(s.model.contact.law, d.model.contact.law);
  EXPECT_EQ(s.model.contact.regularization, d.model.contact.regularization);
  EXPECT_EQ(s.model.contact.exponent, d.model.contact.exponent);
  EXPECT_EQ(s.model.contact.hc_damping, d.model.contact.hc_damping);
  Scenario expected = s;  // everything below the model and initial state is a default
  expected.control = d.control;
  expected.control.theta_h = s.control.theta_h;
  EXPECT_NEAR(s.control.theta_h, d.control.theta_h, 1e-15);
  expected.sensing = d.sensing;
  expected.capture = d.capture;
  expected.run = d.run;
  expected.integrator = d.integrator;
  ExpectSameScenario(s, expected);
}

// --- round trips ---------------------------------------------------------------------

TEST(ScenarioDocumentTest, TomlRoundTripKeepsScenarioAndHash) {
  for (const std::string file :
       {"scenarios/paper-simulation.toml", "scenarios/paper-experiment.toml",
        "tests/planner/data/minimal.toml"}) {
    SCOPED_TRACE(file);
    const ScenarioDocument doc = ScenarioDocument::FromFile(SourcePath(file));
    const ScenarioDocument again = ScenarioDocument::FromString(doc.ToToml(), "resolved.toml");
    ExpectSameScenario(again.Build(), doc.Build());
    EXPECT_EQ(again.Hash(), doc.Hash());
    EXPECT_EQ(again.ToToml(), doc.ToToml());
    EXPECT_EQ(again.ToJson(), doc.ToJson());
  }
}

TEST(ScenarioDocumentTest, CodeScenarioHasTheSameHashAsItsFile) {
  EXPECT_EQ(ScenarioDocument::FromScenario(PaperSimulationScenario()).Hash(),
            PaperSimulationFile().Hash());
  const Scenario mirrored = Mirrored(PaperExperimentScenario());
  ExpectSameScenario(ScenarioDocument::FromScenario(mirrored).Build(), mirrored);
}

TEST(ScenarioDocumentTest, FromScenarioRejectsArmsAFileCannotDescribe) {
  // One tip radius for both arms (different links: arm_links_test.cc).
  Scenario s = PaperSimulationScenario();
  s.model.robot.arms[1].tip_radius = 0.12;
  EXPECT_THROW(ScenarioDocument::FromScenario(s), std::invalid_argument);
}

TEST(ScenarioDocumentTest, HashFollowsValuesNotSpelling) {
  const std::string base = ReadText(SourcePath("tests/planner/data/minimal.toml"));
  const auto hash = [&](const std::string& extra) {
    return ScenarioDocument::FromString(base + extra, "x.toml").Hash();
  };
  const std::string h = hash("");
  EXPECT_EQ(h.size(), 16u);
  EXPECT_EQ(h.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(hash("[run]\nt_max = 120\n"), h);  // the default, written as an integer
  EXPECT_EQ(hash("[run]\nt_max = 1.2e2\n"), h);
  EXPECT_NE(hash("[run]\nt_max = 121.0\n"), h);
  EXPECT_NE(hash("[scenario]\nname = \"other\"\n"), h);
}

TEST(ScenarioDocumentTest, JsonHoldsTheResolvedValuesInFileUnits) {
  const nlohmann::json j = PaperSimulationFile().ToJson();
  EXPECT_EQ(j["scenario"]["name"], "paper-simulation");
  EXPECT_EQ(j["target"]["mass"], 50.0);
  EXPECT_EQ(j["control"]["theta_h_deg"], 40.0);
  EXPECT_EQ(j["chaser"]["links"]["length"], nlohmann::json({0.6, 0.5, 0.25}));
  EXPECT_EQ(j["capture"]["chatter_events"], 50);  // a default, filled in
  EXPECT_EQ(j["integrator"]["name"], "cvode");
  EXPECT_EQ(j["control"]["momentum_compensation"], false);
}

TEST(ScenarioDocumentTest, CopiesAreIndependentAndKeepPositions) {
  const ScenarioDocument original = PaperSimulationFile();
  ScenarioDocument copy = original;
  copy.Set("target.offset=0.03");
  EXPECT_EQ(original.GetNumber("target.offset"), 0.02);
  EXPECT_EQ(copy.GetNumber("target.offset"), 0.03);
  // toml++ drops source positions when nodes are copied; ours must survive copies.
  ScenarioDocument bad = ScenarioDocument::FromString("[target]\nmass = -1\n", "p.toml");
  const ScenarioDocument bad_copy = bad;
  const auto e = ErrorOf([&] { bad_copy.Build(); });
  ASSERT_TRUE(e);
  EXPECT_EQ(e->line(), 2);
  EXPECT_EQ(e->column(), 8);
}

// --- --set -----------------------------------------------------------------------------

TEST(ScenarioOverrideTest, SetOverridesValuesAndConvertsDegrees) {
  ScenarioDocument doc = PaperSimulationFile();
  doc.Set("control.theta_h_deg=30");
  doc.Set(" target.offset = 0.015 ");
  doc.Set("integrator.name=rk4");  // a bare word for a string key
  doc.Set("contact.model=\"hunt-crossley\"");
  doc.Set("control.momentum_compensation=true");
  doc.Set("chaser.links.mass=[25, 21, 13.5]");
  doc.Set("chaser.links.mass[2]=11.5");
  doc.Set("target.velocity=[0.01, -0.02]");
  doc.Set("capture.chatter_events=20.0");  // integral, so fine for an integer key
  const Scenario s = doc.Build();
  EXPECT_EQ(s.control.theta_h, 30 * kDeg);
  EXPECT_EQ(s.initial.target_offset, 0.015);
  EXPECT_EQ(s.integrator.kind, integrators::IntegratorKind::kRk4);
  EXPECT_EQ(s.model.contact.law, dynamics::NormalLaw::kHuntCrossley);
  EXPECT_TRUE(s.control.momentum_compensation);
  for (const dynamics::Arm& arm : s.model.robot.arms) {
    EXPECT_EQ(arm.links[0].mass, 25.0);
    EXPECT_EQ(arm.links[1].mass, 21.0);
    EXPECT_EQ(arm.links[2].mass, 11.5);
  }
  EXPECT_EQ(s.initial.target_velocity, Eigen::Vector2d(0.01, -0.02));
  EXPECT_EQ(s.capture.chatter_events, 20);
  EXPECT_EQ(doc.GetNumber("control.theta_h_deg"), 30.0);
}

TEST(ScenarioOverrideTest, UnknownKeySuggestsTheNearest) {
  ScenarioDocument doc = PaperSimulationFile();
  const auto e = ErrorOf([&] { doc.Set("target.mas=50"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("unknown key 'target.mas' (did you mean 'target.mass'?)"));
  EXPECT_EQ(e->source(), "--set");
  EXPECT_EQ(e->key(), "target.mas");
}

TEST(ScenarioOverrideTest, WrongTypeNamesTheExpectedType) {
  ScenarioDocument doc = PaperSimulationFile();
  const auto e = ErrorOf([&] { doc.Set("target.mass=\"heavy\""); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("--set target.mass=\"heavy\": target.mass = \"heavy\" is a "
                                   "string: expected a number [kg]"));
}

TEST(ScenarioOverrideTest, OutOfRangeIsRejectedAndLeavesTheDocumentUnchanged) {
  ScenarioDocument doc = PaperSimulationFile();
  const auto e = ErrorOf([&] { doc.Set("control.theta_h_deg=95"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("control.theta_h_deg = 95 is out of range: allowed > 0 and "
                                   "<= 90 [deg]"));
  EXPECT_EQ(e->source(), "--set");
  EXPECT_EQ(e->line(), 0);
  EXPECT_EQ(doc.GetNumber("control.theta_h_deg"), 40.0);
  EXPECT_NO_THROW(doc.Build());
}

TEST(ScenarioOverrideTest, MalformedAssignmentsAreRejected) {
  ScenarioDocument doc = PaperSimulationFile();
  auto e = ErrorOf([&] { doc.Set("target.mass"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("expected key=value"));
  e = ErrorOf([&] { doc.Set("target.mass=[1,"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("cannot read '[1,' as a TOML value"));
  e = ErrorOf([&] { doc.Set("target.mass=1\nrun.t_max=5"); });  // one value, not a document
  ASSERT_TRUE(e);
  e = ErrorOf([&] { doc.Set("chaser.links.mass[9]=1"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("index 9 is out of range: chaser.links.mass has 3 entries"));
  e = ErrorOf([&] { doc.Set("target.mass[0]=1"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("target.mass is not an array"));
}

TEST(ScenarioOverrideTest, OverrideProblemsFoundByBuildNameTheOverride) {
  // A per-key check cannot see that the new array no longer matches the link count.
  ScenarioDocument doc = PaperSimulationFile();
  doc.Set("chaser.links.mass=[24, 20]");
  const auto e = ErrorOf([&] { doc.Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("--set chaser.links.mass=[24, 20]: chaser.links.mass has 2 "
                                   "entries but chaser.links.length has 3"));
  EXPECT_EQ(e->source(), "--set");
}

// --- SetNumber / GetNumber ------------------------------------------------------------

TEST(ScenarioSamplingTest, GetNumberReadsFileValuesDefaultsAndElements) {
  const ScenarioDocument doc = PaperSimulationFile();
  EXPECT_EQ(doc.GetNumber("target.mass"), 50.0);
  EXPECT_EQ(doc.GetNumber("control.theta_h_deg"), 40.0);  // degrees, as in the file
  EXPECT_EQ(doc.GetNumber("control.v_max"), 0.2);         // not in the file: the default
  EXPECT_EQ(doc.GetNumber("capture.chatter_events"), 50.0);
  EXPECT_EQ(doc.GetNumber("chaser.links.mass[1]"), 20.0);
  EXPECT_EQ(doc.GetNumber("chaser.arm2_joints_deg[2]"), 60.0);
  EXPECT_EQ(doc.GetNumber("target.velocity[0]"), 0.0);
}

TEST(ScenarioSamplingTest, SetNumberChangesScalarsAndElements) {
  ScenarioDocument doc = PaperSimulationFile();
  doc.SetNumber("chaser.links.mass[1]", 21.5);
  doc.SetNumber("target.offset", 0.025);
  doc.SetNumber("target.spin_deg_s", 15.0);
  doc.SetNumber("control.noise_seed", 7.0);
  doc.SetNumber("chaser.base_size[0]", 1.2);  // an unset array starts from its default
  const Scenario s = doc.Build();
  EXPECT_EQ(s.model.robot.arms[0].links[1].mass, 21.5);
  EXPECT_EQ(s.model.robot.arms[1].links[1].mass, 21.5);
  EXPECT_EQ(s.initial.target_offset, 0.025);
  EXPECT_EQ(s.initial.target_spin, 15.0 * kDeg);
  EXPECT_EQ(s.sensing.seed, 7u);
  EXPECT_EQ(s.model.robot.base.size, Eigen::Vector2d(1.2, 1.0));
  EXPECT_EQ(doc.GetNumber("chaser.links.mass[1]"), 21.5);
}

TEST(ScenarioSamplingTest, SetNumberChecksKeyFormAndRange) {
  ScenarioDocument doc = PaperSimulationFile();
  const auto expect_error = [&](const std::string& key, double value, const std::string& text) {
    SCOPED_TRACE(key);
    const auto e = ErrorOf([&] { doc.SetNumber(key, value); });
    ASSERT_TRUE(e);
    EXPECT_THAT(e->what(), HasSubstr(text));
    EXPECT_EQ(e->source(), "SetNumber");
  };
  expect_error("chaser.links.mass", 1.0, "it is an array, use chaser.links.mass[i]");
  expect_error("chaser.links.mass[3]", 1.0, "index 3 is out of range");
  expect_error("integrator.name", 1.0, "integrator.name is not a numeric key: it is a string");
  expect_error("capture.chatter_events", 2.5, "capture.chatter_events = 2.5 must be an integer");
  expect_error("target.mass", -50.0, "target.mass = -50 is out of range: allowed > 0 [kg]");
  expect_error("chaser.links.mass[0]", std::nan(""), "chaser.links.mass[0] = nan is not a finite");
  expect_error("target.mas", 1.0, "did you mean 'target.mass'?");
  expect_error("target.mass[x]", 1.0, "is not a key");
  EXPECT_EQ(doc.GetNumber("target.mass"), 50.0);
}

TEST(ScenarioSamplingTest, IsNumericKeyKnowsScalarsAndArrayElements) {
  const ScenarioDocument doc = PaperSimulationFile();
  EXPECT_TRUE(doc.IsNumericKey("target.mass"));
  EXPECT_TRUE(doc.IsNumericKey("capture.chatter_events"));
  EXPECT_TRUE(doc.IsNumericKey("chaser.links.inertia[2]"));
  EXPECT_TRUE(doc.IsNumericKey("target.velocity[1]"));
  EXPECT_FALSE(doc.IsNumericKey("chaser.links.inertia[3]"));
  EXPECT_FALSE(doc.IsNumericKey("chaser.links.inertia"));
  EXPECT_FALSE(doc.IsNumericKey("target.mass[0]"));
  EXPECT_FALSE(doc.IsNumericKey("integrator.name"));
  EXPECT_FALSE(doc.IsNumericKey("control.momentum_compensation"));
  EXPECT_FALSE(doc.IsNumericKey("target.mas"));
}

TEST(ScenarioSamplingTest, GetNumberOfAMissingRequiredKeyNamesIt) {
  const ScenarioDocument empty;
  const auto e = ErrorOf([&] { empty.GetNumber("target.mass"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("missing required key 'target.mass'"));
  EXPECT_EQ(empty.GetNumber("control.k_h"), 10.0);
}

// --- mirror image -----------------------------------------------------------------------

TEST(MirroredTest, MirroringTwiceIsTheIdentity) {
  for (const Scenario& s : {PaperSimulationScenario(), PaperExperimentScenario()}) {
    Scenario varied = s;  // make every mirrored quantity non-zero
    varied.initial.base_position = Eigen::Vector2d(0.1, -0.2);
    varied.initial.base_angle = 0.05;
    varied.initial.target_lateral = 0.01;
    varied.initial.target_angle = 0.3;
    varied.initial.target_velocity = Eigen::Vector2d(0.004, 0.002);
    varied.control.theta_p = 0.2;
    ExpectSameScenario(Mirrored(Mirrored(varied)), varied);
  }
}

TEST(MirroredTest, MirrorImageStartsAsTheReflectedScene) {
  Scenario s = PaperSimulationScenario();
  s.initial.base_angle = 0.05;
  s.initial.base_position = Eigen::Vector2d(0.1, 0.0);
  s.initial.target_lateral = 0.01;
  const Scenario m = Mirrored(s);
  std::array<Eigen::Vector2d, 2> tips, mirrored_tips;
  const Eigen::Vector2d target = TargetStart(s, &tips);
  const Eigen::Vector2d mirrored_target = TargetStart(m, &mirrored_tips);
  const auto reflect = [](const Eigen::Vector2d& p) { return Eigen::Vector2d(-p.x(), p.y()); };
  // Arm 1 of the mirror image is the reflection of arm 2, and the target is reflected too.
  EXPECT_NEAR((mirrored_tips[0] - reflect(tips[1])).norm(), 0.0, 1e-12);
  EXPECT_NEAR((mirrored_tips[1] - reflect(tips[0])).norm(), 0.0, 1e-12);
  EXPECT_NEAR((mirrored_target - reflect(target)).norm(), 0.0, 1e-12);
  EXPECT_EQ(m.initial.target_spin, -s.initial.target_spin);
  EXPECT_EQ(m.control.theta_p, -s.control.theta_p);
}

// --- geometry and Validate() on scenarios built in code -------------------------------

TEST(ScenarioValidateTest, TipInsideTheTargetIsRejectedWithThePenetration) {
  // Paper simulation: the tips are 2 x 0.5196 m apart and reach r_t + r_e = 0.45 m; with
  // the target 0.1 m towards arm 2, arm 2's tip is 0.4196 m from its centre: 0.0304 m in.
  ScenarioDocument doc = PaperSimulationFile();
  doc.Set("target.offset=0.1");
  auto e = ErrorOf([&] { doc.Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("initial geometry: tip of arm 2 starts inside the target "
                                   "(penetration 0.0304 m); reduce target.offset"));
  EXPECT_EQ(e->key(), "target.offset");

  doc.Set("target.offset=-0.1");
  e = ErrorOf([&] { doc.Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("tip of arm 1 starts inside the target (penetration 0.0304 "
                                   "m); increase target.offset"));

  doc.Set("target.offset=0");
  doc.Set("target.radius=0.5");
  e = ErrorOf([&] { doc.Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("open the arms"));

  doc.Set("target.radius=0.35");
  doc.Set("target.offset=0.1");
  doc.Set("target.lateral_offset=0.5");  // far off the tips' line: no overlap
  EXPECT_NO_THROW(doc.Build());
}

TEST(ScenarioValidateTest, GeometryErrorInAFilePointsAtTheOffset) {
  std::string text = ReadText(SourcePath("scenarios/paper-simulation.toml"));
  const size_t at = text.find("offset = 0.02");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 13, "offset = 0.09");
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  const auto e = ErrorOf([&] { ScenarioDocument::FromString(text, "paper.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("paper.toml:" + std::to_string(line) +
                                   ":10: initial "
                                   "geometry: tip of arm 2 starts inside the target"));
  EXPECT_EQ(e->line(), line);
}

TEST(ScenarioValidateTest, CodeScenariosAreCheckedInFileTerms) {
  const auto problem = [](auto change) {
    Scenario s = PaperSimulationScenario();
    change(s);
    return s.Validate();
  };
  EXPECT_THAT(problem([](Scenario& s) { s.control.k_h = 0.5; }),
              HasSubstr("control.k_h = 0.5 is out of range: allowed >= 1"));
  EXPECT_THAT(problem([](Scenario& s) { s.control.theta_h = 100 * kDeg; }),
              HasSubstr("control.theta_h_deg = 100 is out of range: allowed > 0 and <= 90 [deg]"));
  EXPECT_EQ(problem([](Scenario& s) { s.control.theta_h = M_PI / 2; }), "");
  EXPECT_THAT(problem([](Scenario& s) { s.model.robot.arms[1].links[0].mass = -1; }),
              HasSubstr("chaser.arm2_links.mass[0] = -1 is out of range: allowed > 0 [kg]"));
  EXPECT_THAT(problem([](Scenario& s) { s.initial.joint_angles[0].pop_back(); }),
              HasSubstr("chaser.arm1_joints_deg has 2 entries but arm 1 has 3 links"));
  EXPECT_THAT(problem([](Scenario& s) { s.initial.target_spin = NAN; }),
              HasSubstr("target.spin_deg_s = nan is not a finite number"));
  EXPECT_THAT(problem([](Scenario& s) { s.sensing.noise_velocity = 1e-3; }),
              HasSubstr("need sampled control"));
  EXPECT_THAT(problem([](Scenario& s) { s.name = ""; }), HasSubstr("scenario.name is empty"));
}

// Check() names the key it found at fault, so a file's line can be found without reading
// the message; the message names the same key.
TEST(ScenarioValidateTest, EachProblemNamesTheFileKeyAtFault) {
  const auto problem = [](auto change) {
    Scenario s = PaperSimulationScenario();
    change(s);
    return s.Check();
  };
  const ScenarioDocument keys = ScenarioDocument::FromScenario(PaperSimulationScenario());
  struct Case {
    std::function<void(Scenario&)> change;
    std::string key;
  };
  const std::vector<Case> cases = {
      {[](Scenario& s) { s.control.k_h = 0.5; }, "control.k_h"},
      {[](Scenario& s) { s.model.robot.arms[1].links[2].mass = -1; }, "chaser.arm2_links.mass[2]"},
      {[](Scenario& s) { s.model.robot.arms[0].links[1].com = 0.9; },
       "chaser.arm1_links.com[1]"},  // a cross-key check: com <= length
      {[](Scenario& s) { s.initial.joint_angles[1].pop_back(); }, "chaser.arm2_joints_deg"},
      {[](Scenario& s) { s.sensing.noise_velocity = 1e-3; }, "control.noise_velocity"},
      {[](Scenario& s) { s.initial.target_offset = 0.1; }, "target.offset"},  // geometry
  };
  for (const Case& c : cases) {
    const std::optional<ScenarioProblem> p = problem(c.change);
    ASSERT_TRUE(p) << c.key;
    EXPECT_EQ(p->key, c.key);
    EXPECT_TRUE(keys.IsNumericKey(p->key) || p->key == "chaser.arm2_joints_deg") << p->key;
    if (c.key != "target.offset") {
      EXPECT_THAT(p->message, HasSubstr(c.key));
    }
  }
  EXPECT_FALSE(problem([](Scenario&) {}));
}

// A model's own check says where the value is (arm, link, name) rather than in words, and a
// scenario turns that into its file key: the shared chaser.links array when the arms agree.
TEST(ScenarioValidateTest, ModelProblemsBecomeFileKeys) {
  dynamics::Model model = PaperSimulationScenario().model;
  model.robot.arms[1].links[0].inertia = -2;
  const std::optional<dynamics::ModelProblem> p = model.Check();
  ASSERT_TRUE(p);
  EXPECT_EQ(p->arm, 1);
  EXPECT_EQ(p->link, 0);
  EXPECT_EQ(p->name, "inertia");
  EXPECT_EQ(p->Text(), "arm2.link1.inertia = -2 is out of range: allowed >= 0");
  EXPECT_EQ(model.Validate(), p->Text());

  model = PaperSimulationScenario().model;
  model.target.mass = 0;
  ASSERT_TRUE(model.Check());
  EXPECT_EQ(model.Check()->arm, -1);
  EXPECT_EQ(model.Check()->Text(), "target.mass = 0 is out of range: allowed > 0");
}

TEST(ScenarioValidateTest, ACrossKeyProblemInAFilePointsAtItsElement) {
  std::string text = ReadText(SourcePath("scenarios/paper-simulation.toml"));
  ScenarioDocument doc = ScenarioDocument::FromString(text, "paper.toml");
  doc.Set("chaser.links.com=[0.25, 0.9, 0.25]");  // com[1] beyond its link's length
  const auto e = ErrorOf([&] { doc.Build(); });
  ASSERT_TRUE(e);
  EXPECT_EQ(e->key(), "chaser.links.com[1]");
  EXPECT_THAT(e->what(), HasSubstr("--set chaser.links.com=[0.25, 0.9, 0.25]: chaser.links.com[1] "
                                   "= 0.9 is out of range: allowed <= chaser.links.length[1]"));
}

// --- documentation --------------------------------------------------------------------

// docs/scenarios.md holds SchemaMarkdown() between these markers. To regenerate it, run
// this test with RECAP_UPDATE_DOCS=1.
TEST(ScenarioDocsTest, KeyTableInTheDocsMatchesTheSchema) {
  const std::string begin_marker = "<!-- BEGIN KEY TABLE (generated by SchemaMarkdown()) -->\n";
  const std::string end_marker = "<!-- END KEY TABLE -->";
  const std::string path = SourcePath("docs/scenarios.md");
  std::string docs = ReadText(path);
  const size_t begin = docs.find(begin_marker);
  const size_t end = docs.find(end_marker);
  ASSERT_NE(begin, std::string::npos) << path << " lacks " << begin_marker;
  ASSERT_NE(end, std::string::npos) << path << " lacks " << end_marker;
  const size_t start = begin + begin_marker.size();
  const std::string expected = SchemaMarkdown();
  const std::string actual = docs.substr(start, end - start);
  if (actual != expected && std::getenv("RECAP_UPDATE_DOCS") != nullptr) {
    docs.replace(start, end - start, expected);
    std::ofstream(path) << docs;
    GTEST_SKIP() << "rewrote the key table of " << path;
  }
  EXPECT_EQ(actual, expected) << "The key table of " << path << " is out of date. Regenerate "
                              << "it with: RECAP_UPDATE_DOCS=1 planner_test "
                              << "--gtest_filter=ScenarioDocsTest.*";
}

}  // namespace
}  // namespace recap::planner
