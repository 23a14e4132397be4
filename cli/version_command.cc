// `recap version`: the version and the build, for bug reports and result files.
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <memory>

#include "commands.h"
#include "recap/common/version.h"
#include "recap/integrators/integrator.h"

namespace recap::cli {
namespace {

constexpr bool kSanitized =
#if defined(__SANITIZE_ADDRESS__)
    true;
#else
    false;
#endif

void PrintVersion(bool build) {
  fmt::print("recap {}\n", common::RecapVersion());
  if (!build) return;
  fmt::print("build type: {}\n", RECAP_BUILD_TYPE);
  fmt::print("compiler: {} {}, C++ {}\n", RECAP_CXX_COMPILER_ID, RECAP_CXX_COMPILER_VERSION,
             __cplusplus);
  fmt::print("sanitizers: {}\n", kSanitized ? "address, undefined" : "none");
  fmt::print("profile-guided optimisation: {}\n", ProfileGuidedOptimisation());
  fmt::print("fmt {}.{}.{}, CLI11 {}\n", FMT_VERSION / 10000, FMT_VERSION / 100 % 100,
             FMT_VERSION % 100, CLI11_VERSION);
  fmt::print("{}\n", integrators::SundialsLibrary());
}

}  // namespace

void RegisterVersion(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("version", "Print the version (--build: how it was built)");
  auto build = std::make_shared<bool>(false);
  cmd->add_flag("--build", *build, "Also print the build type, compiler and sanitizers");
  cmd->callback([build] { PrintVersion(*build); });
}

RECAP_COMMAND(90, RegisterVersion);

}  // namespace recap::cli
