// Scenario files: the paper's files equal the scenarios built in code, overrides and
// sampling go through the same checks as files, and every bad input gets a message that
// names the key, the allowed range and where it was written.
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

namespace recap::planner {
namespace {

using ::testing::HasSubstr;

constexpr double kDeg = M_PI / 180.0;

std::string SourcePath(const std::string& relative) {
  return std::string(RECAP_SOURCE_DIR) + "/" + relative;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Every field of a Scenario, compared exactly: a file must reproduce the code bit for bit.
void ExpectSameScenario(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  const dynamics::Robot& ra = a.model.robot;
  const dynamics::Robot& rb = b.model.robot;
  EXPECT_EQ(ra.base.mass, rb.base.mass);
  EXPECT_EQ(ra.base.inertia, rb.base.inertia);
  EXPECT_EQ(ra.base.size, rb.base.size);
  for (int k = 0; k < dynamics::kNumArms; ++k) {
    SCOPED_TRACE("arm " + std::to_string(k + 1));
    EXPECT_EQ(ra.arms[k].mount, rb.arms[k].mount);
    EXPECT_EQ(ra.arms[k].tip_radius, rb.arms[k].tip_radius);
    ASSERT_EQ(ra.arms[k].links.size(), rb.arms[k].links.size());
    for (size_t j = 0; j < ra.arms[k].links.size(); ++j) {
      SCOPED_TRACE("link " + std::to_string(j + 1));
      EXPECT_EQ(ra.arms[k].links[j].length, rb.arms[k].links[j].length);
      EXPECT_EQ(ra.arms[k].links[j].com, rb.arms[k].links[j].com);
      EXPECT_EQ(ra.arms[k].links[j].mass, rb.arms[k].links[j].mass);
      EXPECT_EQ(ra.arms[k].links[j].inertia, rb.arms[k].links[j].inertia);
    }
    EXPECT_EQ(a.initial.joint_angles[k], b.initial.joint_angles[k]);
  }
  EXPECT_EQ(a.model.target.radius, b.model.target.radius);
  EXPECT_EQ(a.model.target.mass, b.model.target.mass);
  EXPECT_EQ(a.model.target.inertia, b.model.target.inertia);
  const dynamics::Contact& ca = a.model.contact;
  const dynamics::Contact& cb = b.model.contact;
  EXPECT_EQ(ca.law, cb.law);
  EXPECT_EQ(ca.stiffness, cb.stiffness);
  EXPECT_EQ(ca.damping, cb.damping);
  EXPECT_EQ(ca.friction, cb.friction);
  EXPECT_EQ(ca.regularization, cb.regularization);
  EXPECT_EQ(ca.exponent, cb.exponent);
  EXPECT_EQ(ca.hc_damping, cb.hc_damping);

  EXPECT_EQ(a.initial.base_position, b.initial.base_position);
  EXPECT_EQ(a.initial.base_angle, b.initial.base_angle);
  EXPECT_EQ(a.initial.target_offset, b.initial.target_offset);
  EXPECT_EQ(a.initial.target_lateral, b.initial.target_lateral);
  EXPECT_EQ(a.initial.target_angle, b.initial.target_angle);
  EXPECT_EQ(a.initial.target_velocity, b.initial.target_velocity);
  EXPECT_EQ(a.initial.target_spin, b.initial.target_spin);

  const ControlParams& pa = a.control;
  const ControlParams& pb = b.control;
  EXPECT_EQ(pa.theta_p, pb.theta_p);
  EXPECT_EQ(pa.theta_h, pb.theta_h);
  EXPECT_EQ(pa.k_h, pb.k_h);
  EXPECT_EQ(pa.approach_speed, pb.approach_speed);
  EXPECT_EQ(pa.v_max, pb.v_max);
  EXPECT_EQ(pa.v_min, pb.v_min);
  EXPECT_EQ(pa.eta, pb.eta);
  EXPECT_EQ(pa.dls_damping, pb.dls_damping);
  EXPECT_EQ(pa.delta_on, pb.delta_on);
  EXPECT_EQ(pa.momentum_compensation, pb.momentum_compensation);
  EXPECT_EQ(pa.approach_through_first_contact, pb.approach_through_first_contact);
  EXPECT_EQ(pa.kp, pb.kp);
  EXPECT_EQ(pa.kd, pb.kd);
  EXPECT_EQ(pa.tau_max, pb.tau_max);

  EXPECT_EQ(a.sensing.rate_hz, b.sensing.rate_hz);
  EXPECT_EQ(a.sensing.delay, b.sensing.delay);
  EXPECT_EQ(a.sensing.noise_position, b.sensing.noise_position);
  EXPECT_EQ(a.sensing.noise_velocity, b.sensing.noise_velocity);
  EXPECT_EQ(a.sensing.seed, b.sensing.seed);

  EXPECT_EQ(a.capture.v_tol, b.capture.v_tol);
  EXPECT_EQ(a.capture.dwell, b.capture.dwell);
  EXPECT_EQ(a.capture.escape_radius, b.capture.escape_radius);
  EXPECT_EQ(a.capture.singular_tol, b.capture.singular_tol);
  EXPECT_EQ(a.capture.chatter_events, b.capture.chatter_events);
  EXPECT_EQ(a.capture.chatter_window, b.capture.chatter_window);

  EXPECT_EQ(a.run.t_max, b.run.t_max);
  EXPECT_EQ(a.run.output_rate, b.run.output_rate);

  const integrators::IntegratorOptions& ia = a.integrator;
  const integrators::IntegratorOptions& ib = b.integrator;
  EXPECT_EQ(ia.kind, ib.kind);
  EXPECT_EQ(ia.rtol, ib.rtol);
  EXPECT_EQ(ia.atol, ib.atol);
  EXPECT_EQ(ia.max_step, ib.max_step);
  EXPECT_EQ(ia.max_order, ib.max_order);
  EXPECT_EQ(ia.initial_step, ib.initial_step);
  EXPECT_EQ(ia.max_steps, ib.max_steps);
  EXPECT_EQ(ia.rk4_step, ib.rk4_step);
  EXPECT_EQ(ia.event_tolerance, ib.event_tolerance);
}

// The message of the InputError that `f` throws ("" and a test failure if none).
template <typename F>
std::optional<InputError> ErrorOf(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an InputError";
  return std::nullopt;
}

ScenarioDocument PaperSimulationFile() {
  return ScenarioDocument::FromFile(SourcePath("scenarios/paper-simulation.toml"));
}

// The target's start as scenario.h defines it, derived here from the tips independently.
Eigen::Vector2d TargetStart(const Scenario& s, std::array<Eigen::Vector2d, 2>* tips) {
  const dynamics::Robot& robot = s.model.robot;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(robot.Dof());
  q << s.initial.base_position, s.initial.base_angle,
      Eigen::Map<const Eigen::VectorXd>(s.initial.joint_angles[0].data(), robot.NumLinks(0)),
      Eigen::Map<const Eigen::VectorXd>(s.initial.joint_angles[1].data(), robot.NumLinks(1));
  dynamics::RobotData<double> data(robot);
  dynamics::ForwardKinematics(robot, q, Eigen::VectorXd::Zero(robot.Dof()), data);
  *tips = {data.tip_position[0], data.tip_position[1]};
  const Eigen::Vector2d u = (data.tip_position[1] - data.tip_position[0]).normalized();
  const Eigen::Vector2d lateral(-u.y(), u.x());
  return 0.5 * (data.tip_position[0] + data.tip_position[1]) + s.initial.target_offset * u +
         s.initial.target_lateral * lateral;
}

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
