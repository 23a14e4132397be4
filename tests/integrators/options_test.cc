// Options, names and the factory: user input is checked with messages naming the key.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <ostream>
#include <stdexcept>
#include <string>

#include "recap/integrators/integrator.h"

namespace recap::integrators {
namespace {

TEST(IntegratorKindTest, NamesRoundTrip) {
  for (IntegratorKind kind :
       {IntegratorKind::kCvodeBdf, IntegratorKind::kArkodeErk, IntegratorKind::kRk4}) {
    EXPECT_EQ(ParseIntegratorKind(ToString(kind)), kind);
  }
  EXPECT_EQ(ToString(IntegratorKind::kCvodeBdf), "cvode");
  EXPECT_EQ(ToString(IntegratorKind::kArkodeErk), "arkode-erk");
  EXPECT_EQ(ToString(IntegratorKind::kRk4), "rk4");
}

TEST(IntegratorKindTest, UnknownNameListsTheAllowedOnes) {
  try {
    ParseIntegratorKind("euler");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("euler"), std::string::npos) << message;
    EXPECT_NE(message.find("\"cvode\", \"arkode-erk\", \"rk4\""), std::string::npos) << message;
  }
}

TEST(IntegratorOptionsTest, DefaultsAreValid) { EXPECT_EQ(IntegratorOptions{}.Validate(), ""); }

TEST(IntegratorOptionsTest, NegativeRtolIsRejectedWithKeyValueAndRange) {
  IntegratorOptions options;
  options.rtol = -1;
  EXPECT_EQ(options.Validate(), "integrator.rtol = -1 is out of range: allowed 0 < rtol < 1");
}

struct BadOption {
  const char* key;
  void (*spoil)(IntegratorOptions&);
};

void PrintTo(const BadOption& bad, std::ostream* out) { *out << bad.key; }

class IntegratorOptionsRejectTest : public ::testing::TestWithParam<BadOption> {};

TEST_P(IntegratorOptionsRejectTest, MessageNamesTheKey) {
  IntegratorOptions options;
  GetParam().spoil(options);
  const std::string message = options.Validate();
  EXPECT_NE(message.find(std::string("integrator.") + GetParam().key + " = "), std::string::npos)
      << message;
  EXPECT_NE(message.find("allowed"), std::string::npos) << message;
  EXPECT_THROW(MakeIntegrator(options), std::invalid_argument);
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

INSTANTIATE_TEST_SUITE_P(
    EveryBound, IntegratorOptionsRejectTest,
    ::testing::Values(
        BadOption{"rtol", [](IntegratorOptions& o) { o.rtol = 0.0; }},
        BadOption{"rtol", [](IntegratorOptions& o) { o.rtol = 1.0; }},
        BadOption{"rtol", [](IntegratorOptions& o) { o.rtol = kNaN; }},
        BadOption{"atol", [](IntegratorOptions& o) { o.atol = 0.0; }},
        BadOption{"atol", [](IntegratorOptions& o) { o.atol = INFINITY; }},
        BadOption{"max_step", [](IntegratorOptions& o) { o.max_step = -1e-3; }},
        BadOption{"max_order", [](IntegratorOptions& o) { o.max_order = 0; }},
        BadOption{"max_order", [](IntegratorOptions& o) { o.max_order = 6; }},
        BadOption{"initial_step", [](IntegratorOptions& o) { o.initial_step = -1.0; }},
        BadOption{"max_steps", [](IntegratorOptions& o) { o.max_steps = 0; }},
        BadOption{"rk4_step", [](IntegratorOptions& o) { o.rk4_step = 0.0; }},
        BadOption{"rk4_step", [](IntegratorOptions& o) { o.rk4_step = kNaN; }},
        BadOption{"event_tolerance", [](IntegratorOptions& o) { o.event_tolerance = -1e-12; }},
        BadOption{"max_steps_between_jacobians",
                  [](IntegratorOptions& o) { o.max_steps_between_jacobians = -1; }},
        BadOption{"kind", [](IntegratorOptions& o) { o.kind = static_cast<IntegratorKind>(7); }}),
    [](const ::testing::TestParamInfo<BadOption>& info) {
      return std::string(info.param.key) + "_" + std::to_string(info.index);
    });

TEST(IntegratorOptionsTest, EveryViolationIsReported) {
  IntegratorOptions options;
  options.rtol = 2.0;
  options.max_order = 9;
  const std::string message = options.Validate();
  EXPECT_NE(message.find("integrator.rtol = 2"), std::string::npos) << message;
  EXPECT_NE(message.find("integrator.max_order = 9"), std::string::npos) << message;
}

TEST(MakeIntegratorTest, BuildsTheRequestedKind) {
  for (IntegratorKind kind :
       {IntegratorKind::kCvodeBdf, IntegratorKind::kArkodeErk, IntegratorKind::kRk4}) {
    IntegratorOptions options;
    options.kind = kind;
    EXPECT_EQ(MakeIntegrator(options)->Kind(), kind);
  }
}

}  // namespace
}  // namespace recap::integrators
