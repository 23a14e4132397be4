// Arms with links of their own (docs/scenarios.md, "Arms"): chaser.arm1_links and
// chaser.arm2_links override the shared chaser.links for one arm; the file form of a
// scenario with different arms is written and read back exactly; every problem names the
// key of the arm it concerns; and control.dls_damping = 0 is refused where J_g J_g^T is
// singular for every configuration.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "recap/planner/scenario.h"
#include "recap/planner/scenario_io.h"
#include "scenario_test_support.h"

namespace recap::planner {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testing_support::ErrorOf;
using testing_support::ExpectSameArms;

// The smallest valid file (tests/planner/data/minimal.toml, one link per arm) without its
// links table; each test adds the links it is about.
const char* const kBase = R"(base_mass = 10.0
base_inertia = 1.0
mount = [0.2, 0.1]
tip_radius = 0.05

[target]
mass = 2.0
inertia = 0.04
radius = 0.1

[contact]
stiffness = 900.0
damping = 6.0
friction = 0.1
)";

const char* const kSharedOneLink = R"(
[chaser.links]
length = [0.5]
com = [0.25]
mass = [1.0]
inertia = [0.02]
)";

// Arm 2 with two links: 0.3 m and 0.25 m, heavier than arm 1's.
const char* const kArm2TwoLinks = R"(
[chaser.arm2_links]
length = [0.3, 0.25]
com = [0.15, 0.1]
mass = [1.5, 0.5]
inertia = [0.01, 0.003]
)";

const char* const kJoints = R"(arm1_joints_deg = [30.0]
arm2_joints_deg = [-60.0, 60.0]
)";

std::string File(const std::string& links, const std::string& joints = kJoints) {
  return "[chaser]\n" + joints + kBase + links;
}

// The line (1-based) of the first occurrence of `text` in `file`.
int LineOf(const std::string& file, const std::string& text) {
  const size_t at = file.find(text);
  int line = 1;
  for (size_t i = 0; i < at; ++i) line += file[i] == '\n';
  return line;
}

TEST(ArmLinksTest, AnArmTableOverridesTheSharedTableForThatArmOnly) {
  const Scenario s =
      ScenarioDocument::FromString(File(std::string(kSharedOneLink) + kArm2TwoLinks), "a.toml")
          .Build();
  const auto& arm1 = s.model.robot.arms[0].links;
  const auto& arm2 = s.model.robot.arms[1].links;
  ASSERT_EQ(arm1.size(), 1u);
  ASSERT_EQ(arm2.size(), 2u);
  EXPECT_EQ(arm1[0].length, 0.5);
  EXPECT_EQ(arm1[0].mass, 1.0);
  EXPECT_EQ(arm2[1].length, 0.25);
  EXPECT_EQ(arm2[1].com, 0.1);
  EXPECT_EQ(arm2[0].mass, 1.5);
  EXPECT_EQ(arm2[1].inertia, 0.003);
  EXPECT_EQ(s.model.robot.NumJoints(), 3);
}

TEST(ArmLinksTest, TwoArmTablesNeedNoSharedTable) {
  const std::string arm1 = R"(
[chaser.arm1_links]
length = [0.5]
com = [0.25]
mass = [1.0]
inertia = [0.02]
)";
  const Scenario s = ScenarioDocument::FromString(File(arm1 + kArm2TwoLinks), "a.toml").Build();
  EXPECT_EQ(s.model.robot.NumLinks(0), 1);
  EXPECT_EQ(s.model.robot.NumLinks(1), 2);
  // With one arm table only, the other arm has no links: the shared table is required.
  const auto e =
      ErrorOf([&] { ScenarioDocument::FromString(File(kArm2TwoLinks), "b.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("missing required key 'chaser.links.length'"));
  EXPECT_THAT(e->what(), HasSubstr("or give both chaser.arm1_links.length and "
                                   "chaser.arm2_links.length"));
}

TEST(ArmLinksTest, AnArmTableMayOverrideSomeFieldsOnly) {
  // Arm 2 keeps the shared lengths, centres and inertias but has heavier links.
  const std::string links = std::string(kSharedOneLink) + "\n[chaser.arm2_links]\nmass = [3.0]\n";
  const Scenario s = ScenarioDocument::FromString(File(links,
                                                       "arm1_joints_deg = [30.0]\n"
                                                       "arm2_joints_deg = [-30.0]\n"),
                                                  "a.toml")
                         .Build();
  EXPECT_EQ(s.model.robot.arms[0].links[0].mass, 1.0);
  EXPECT_EQ(s.model.robot.arms[1].links[0].mass, 3.0);
  EXPECT_EQ(s.model.robot.arms[1].links[0].length, 0.5);
}

TEST(ArmLinksTest, JointAnglesAreCountedAgainstTheirOwnArm) {
  const std::string file = File(std::string(kSharedOneLink) + kArm2TwoLinks,
                                "arm1_joints_deg = [30.0]\narm2_joints_deg = [-60.0]\n");
  const auto e = ErrorOf([&] { ScenarioDocument::FromString(file, "j.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("chaser.arm2_joints_deg has 1 entries but arm 2 has 2 links "
                                   "(chaser.arm2_links.length)"));
  EXPECT_EQ(e->line(), LineOf(file, "arm2_joints_deg"));
}

TEST(ArmLinksTest, EveryArrayOfAnArmHasOneEntryPerLinkOfThatArm) {
  // Arm 2 has two lengths but takes the shared single mass: a mismatch in arm 2 alone.
  const std::string links = std::string(kSharedOneLink) +
                            "\n[chaser.arm2_links]\nlength = [0.3, 0.25]\ncom = [0.15, 0.1]\n"
                            "inertia = [0.01, 0.003]\n";
  const std::string file = File(links);
  const auto e = ErrorOf([&] { ScenarioDocument::FromString(file, "m.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("chaser.links.mass has 1 entries but chaser.arm2_links.length "
                                   "has 2: every links array of arm 2"));
  // Arm 1 is consistent and not blamed.
  EXPECT_THAT(e->what(), Not(HasSubstr("arm 1")));
  EXPECT_EQ(e->line(), LineOf(file, "mass = [1.0]"));
}

TEST(ArmLinksTest, ACentreOfMassBeyondItsLinkNamesTheArmKey) {
  const std::string links = std::string(kSharedOneLink) +
                            "\n[chaser.arm2_links]\nlength = [0.3, 0.25]\ncom = [0.15, 0.3]\n"
                            "mass = [1.5, 0.5]\ninertia = [0.01, 0.003]\n";
  const std::string file = File(links);
  const auto e = ErrorOf([&] { ScenarioDocument::FromString(file, "c.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("chaser.arm2_links.com[1] = 0.3 is out of range: allowed <= "
                                   "chaser.arm2_links.length[1] = 0.25"));
  EXPECT_EQ(e->line(), LineOf(file, "com = [0.15, 0.3]"));
}

TEST(ArmLinksTest, ASharedValueThatNoArmUsesIsRefused) {
  const std::string arm1 = "\n[chaser.arm1_links]\nmass = [2.0]\n";
  const std::string arm2 = "\n[chaser.arm2_links]\nmass = [3.0]\n";
  const std::string joints = "arm1_joints_deg = [30.0]\narm2_joints_deg = [-30.0]\n";
  const std::string file = File(std::string(kSharedOneLink) + arm1 + arm2, joints);
  const auto e = ErrorOf([&] { ScenarioDocument::FromString(file, "u.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("chaser.links.mass has no effect: both arms have their own"));
  // Overriding both arms from the command line over a file's shared table is what the user
  // asked for; sampling the shared value then would change nothing, so that is refused.
  ScenarioDocument doc = ScenarioDocument::FromString(File(kSharedOneLink, joints), "s.toml");
  doc.Set("chaser.arm1_links.mass=[2.0]");
  doc.Set("chaser.arm2_links.mass=[3.0]");
  const Scenario s = doc.Build();
  EXPECT_EQ(s.model.robot.arms[0].links[0].mass, 2.0);
  EXPECT_EQ(s.model.robot.arms[1].links[0].mass, 3.0);
  doc.SetNumber("chaser.links.mass[0]", 5.0);
  const auto f = ErrorOf([&] { doc.Build(); });
  ASSERT_TRUE(f);
  EXPECT_THAT(f->what(), HasSubstr("SetNumber(chaser.links.mass[0], 5): chaser.links.mass has no "
                                   "effect"));
}

TEST(ArmLinksTest, SamplingAnArmElementStartsFromTheSharedArray) {
  const std::string joints = "arm1_joints_deg = [30.0]\narm2_joints_deg = [-30.0]\n";
  ScenarioDocument doc = ScenarioDocument::FromString(File(kSharedOneLink, joints), "s.toml");
  EXPECT_TRUE(doc.IsNumericKey("chaser.arm2_links.mass[0]"));
  EXPECT_FALSE(doc.IsNumericKey("chaser.arm2_links.mass[1]"));
  EXPECT_EQ(doc.GetNumber("chaser.arm2_links.mass[0]"), 1.0);  // not given: the shared value
  doc.SetNumber("chaser.arm2_links.mass[0]", 1.25);
  EXPECT_EQ(doc.GetNumber("chaser.arm2_links.mass[0]"), 1.25);
  EXPECT_EQ(doc.GetNumber("chaser.arm1_links.mass[0]"), 1.0);
  const Scenario s = doc.Build();
  EXPECT_EQ(s.model.robot.arms[0].links[0].mass, 1.0);
  EXPECT_EQ(s.model.robot.arms[1].links[0].mass, 1.25);
  EXPECT_EQ(s.model.robot.arms[1].links[0].length, 0.5);
  // With both arms' own masses there is no shared mass to read.
  doc.SetNumber("chaser.arm1_links.mass[0]", 1.5);
  ScenarioDocument both = ScenarioDocument::FromString(doc.ToToml(), "resolved.toml");
  const auto e = ErrorOf([&] { both.GetNumber("chaser.links.mass[0]"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("chaser.links.mass is not set: both arms have their own"));
  EXPECT_FALSE(both.IsNumericKey("chaser.links.mass[0]"));
  const auto f = ErrorOf([&] { both.SetNumber("chaser.links.mass[0]", 2.0); });
  ASSERT_TRUE(f);
  EXPECT_THAT(f->what(), HasSubstr("SetNumber(chaser.links.mass[0], 2): chaser.links.mass is not "
                                   "set: both arms have their own (chaser.arm1_links.mass and "
                                   "chaser.arm2_links.mass); set those"));
}

TEST(ArmLinksTest, DifferentArmsAreWrittenAndReadBackExactly) {
  const ScenarioDocument doc =
      ScenarioDocument::FromString(File(std::string(kSharedOneLink) + kArm2TwoLinks), "a.toml");
  const Scenario s = doc.Build();
  // From the scenario in code: its file form, the TOML text, and the text read again.
  const ScenarioDocument from_code = ScenarioDocument::FromScenario(s);
  const std::string toml = from_code.ToToml();
  EXPECT_THAT(toml, HasSubstr("[chaser.arm1_links]"));
  EXPECT_THAT(toml, HasSubstr("[chaser.arm2_links]"));
  EXPECT_THAT(toml, Not(HasSubstr("[chaser.links]")));  // every field differs
  const ScenarioDocument again = ScenarioDocument::FromString(toml, "resolved.toml");
  ExpectSameArms(again.Build(), s);
  EXPECT_EQ(again.Hash(), doc.Hash());
  EXPECT_EQ(from_code.Hash(), doc.Hash());
  EXPECT_EQ(again.ToJson(), doc.ToJson());
  EXPECT_EQ(again.ToJson()["chaser"]["arm2_links"]["length"], nlohmann::json({0.3, 0.25}));
  // The mirror image swaps the arms' tables; it too has a file form.
  const Scenario m = Mirrored(s);
  EXPECT_EQ(m.model.robot.NumLinks(0), 2);
  ExpectSameArms(ScenarioDocument::FromScenario(m).Build(), m);
}

TEST(ArmLinksTest, OnlyTheFieldsThatDifferAreWrittenPerArm) {
  Scenario s = PaperSimulationScenario();
  s.model.robot.arms[1].links[2].mass = 13.0;
  const std::string toml = ScenarioDocument::FromScenario(s).ToToml();
  EXPECT_THAT(toml, HasSubstr("[chaser.links]\nlength = [0.6, 0.5, 0.25]"));
  EXPECT_THAT(toml, HasSubstr("[chaser.arm1_links]\nmass = [24.0, 20.0, 12.0]"));
  EXPECT_THAT(toml, HasSubstr("[chaser.arm2_links]\nmass = [24.0, 20.0, 13.0]"));
  ExpectSameArms(ScenarioDocument::FromString(toml, "r.toml").Build(), s);
}

TEST(ArmLinksTest, AnArmTableEqualToTheSharedOneChangesNothing) {
  // Same arms, spelled two ways: the same resolved content and hash as the paper's file.
  const ScenarioDocument paper = ScenarioDocument::FromScenario(PaperSimulationScenario());
  ScenarioDocument spelled = paper;
  spelled.Set("chaser.arm2_links.mass=[24, 20, 12]");
  EXPECT_EQ(spelled.Hash(), paper.Hash());
  EXPECT_EQ(spelled.ToToml(), paper.ToToml());
  EXPECT_THAT(paper.ToToml(), Not(HasSubstr("arm1_links")));
}

TEST(ArmLinksTest, FromScenarioStillRejectsWhatAFileCannotDescribe) {
  Scenario s = PaperSimulationScenario();
  s.model.robot.arms[1].tip_radius = 0.12;
  EXPECT_THROW(ScenarioDocument::FromScenario(s), std::invalid_argument);
  s = PaperSimulationScenario();
  s.model.robot.arms[1].mount.y() = 0.6;
  EXPECT_THROW(ScenarioDocument::FromScenario(s), std::invalid_argument);
}

TEST(ArmLinksTest, CodeScenariosNameTheArmKeyWhereTheArmsDiffer) {
  Scenario s = PaperSimulationScenario();
  s.model.robot.arms[1].links.pop_back();
  s.initial.joint_angles[1].pop_back();
  s.model.robot.arms[1].links[0].inertia = -1.0;
  EXPECT_THAT(s.Validate(), HasSubstr("chaser.arm2_links.inertia[0] = -1 is out of range"));
  s.model.robot.arms[1].links[0].inertia = 0.5;
  EXPECT_EQ(s.Validate(), "");
  s.initial.joint_angles[0].pop_back();
  EXPECT_THAT(s.Validate(), HasSubstr("chaser.arm1_joints_deg has 2 entries but arm 1 has 3 links "
                                      "(chaser.arm1_links.length)"));
}

TEST(ArmLinksTest, SetOnAnArmKeyIsCheckedAtOnce) {
  ScenarioDocument doc = ScenarioDocument::FromScenario(PaperSimulationScenario());
  auto e = ErrorOf([&] { doc.Set("chaser.arm2_links.mass=[24, -20, 12]"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("chaser.arm2_links.mass[1] = -20 is out of range: allowed > 0"));
  e = ErrorOf([&] { doc.Set("chaser.arm3_links.mass=[1]"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("did you mean 'chaser.arm1_links.mass'"));
  e = ErrorOf([&] { doc.Set("chaser.arm2_link.mass=[1]"); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("did you mean 'chaser.arm2_links.mass'"));
}

// --- control.dls_damping = 0 -------------------------------------------------------------

TEST(DlsDampingTest, ZeroIsRefusedWhenTheArmsHaveFewerThanSixJoints) {
  // J_g is 6 x n: with n < 6 joints J_g J_g^T has rank n < 6 in every configuration, so the
  // undamped inverse does not exist.
  const std::string file =
      File(std::string(kSharedOneLink) + kArm2TwoLinks) + "\n[control]\ndls_damping = 0\n";
  const auto e = ErrorOf([&] { ScenarioDocument::FromString(file, "d.toml").Build(); });
  ASSERT_TRUE(e);
  EXPECT_THAT(e->what(), HasSubstr("control.dls_damping = 0 is not allowed for a chaser with 3 "
                                   "joints in all (1 + 2)"));
  EXPECT_THAT(e->what(), HasSubstr("J_g J_g^T is singular"));
  EXPECT_THAT(e->what(), HasSubstr("control.dls_damping > 0"));
  EXPECT_EQ(e->line(), LineOf(file, "dls_damping"));
  // The paper's 3 + 3 joints can be invertible: 0 stays allowed there.
  Scenario s = PaperSimulationScenario();
  s.control.dls_damping = 0.0;
  EXPECT_EQ(s.Validate(), "");
  // 2 + 3 joints: refused in code as well.
  s.model.robot.arms[0].links.pop_back();
  s.initial.joint_angles[0].pop_back();
  EXPECT_THAT(s.Validate(), HasSubstr("5 joints in all (2 + 3)"));
  s.control.dls_damping = 1e-3;
  EXPECT_EQ(s.Validate(), "");
}

}  // namespace
}  // namespace recap::planner
