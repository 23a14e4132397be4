// recap: the command-line front end. Each subcommand lives in cli/<name>_command.cc and is
// registers itself with RECAP_COMMAND (commands.h); exit statuses are documented in cli/commands.h.
#include <fmt/core.h>

#include <glog/logging.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.h"
#include "recap/common/output.h"
#include "recap/common/version.h"

namespace recap::cli {
namespace {

// The registry of subcommands (RECAP_COMMAND in each cli/*_command.cc), built during static
// initialisation; a function-local static so that it exists before the first AddCommand.
std::vector<std::pair<int, CommandRegistrar>>& Registry() {
  static std::vector<std::pair<int, CommandRegistrar>> registry;
  return registry;
}

std::string CommandNames(const CLI::App& app) {
  std::string names;
  const auto named = [](const CLI::App* sub) { return !sub->get_name().empty(); };
  for (const CLI::App* sub : app.get_subcommands(named)) {
    if (!names.empty()) names += ", ";
    names += sub->get_name();
  }
  return names;
}

// The command whose arguments failed to parse: recap itself or its deepest parsed subcommand.
const CLI::App& FailingCommand(const CLI::App& app) {
  const CLI::App* command = &app;
  while (!command->get_subcommands().empty()) command = command->get_subcommands().front();
  return *command;
}

// "recap" or "recap simulate", for the hint that follows an error.
std::string CommandPath(const CLI::App& command) {
  const CLI::App* parent = command.get_parent();
  return parent == nullptr ? command.get_name() : CommandPath(*parent) + " " + command.get_name();
}

// CLI11's own wording, made specific where the cause is known: an unknown command or option.
std::string ParseErrorMessage(const CLI::App& app, const CLI::ParseError& e) {
  const CLI::App& failing = FailingCommand(app);
  const std::vector<std::string> extras = failing.remaining();
  const bool extras_error = dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr;
  const bool missing_command =
      dynamic_cast<const CLI::RequiredError*>(&e) != nullptr && &failing == &app;
  if ((extras_error || missing_command) && !extras.empty()) {
    const std::string& first = extras.front();
    if (!first.empty() && first.front() == '-') {
      return fmt::format("unknown option '{}'", first);
    }
    if (&failing == &app) {
      return fmt::format("unknown command '{}' (commands: {})", first, CommandNames(app));
    }
    return fmt::format("unexpected argument '{}'", first);
  }
  if (missing_command) {
    return fmt::format("a command is required (commands: {})", CommandNames(app));
  }
  return e.what();
}

void PrintError(const std::string& message) {
  fmt::print(stderr, "recap: error: {}\n", message);
}

// Ceres logs through glog: a rank-deficient covariance, for one, as an ERROR line prefixed
// "Logging before InitGoogleLogging()". recap reports everything Ceres tells it (solver
// summaries, a failed covariance) in its own words, so glog keeps to stderr and to fatal
// errors only.
void QuietLibraryLogging(const char* program) {
  static bool done = false;
  if (done) return;
  done = true;
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = google::GLOG_FATAL;
  google::InitGoogleLogging(program);
}

int Run(int argc, char** argv) {
  QuietLibraryLogging(argc > 0 ? argv[0] : "recap");
  // A batch job that should queue behind another writer of its folder (docs/reliability.md).
  if (const char* wait = std::getenv("RECAP_WAIT_LOCK");
      wait && *wait && std::string(wait) != "0") {
    common::SetWaitForLocks(true);
  }
  CLI::App app{
      "recap: capture of a spinning object by a free-floating dual-arm space robot through\n"
      "repeated impacts (Nagaoka, Kameoka and Yoshida, Front. Robot. AI 5:115, 2018).",
      "recap"};
  app.set_version_flag("--version", std::string("recap ") + common::RecapVersion());
  app.require_subcommand(1);
  app.footer("Exit status: 0 success, 1 internal error, 2 usage or input error.");
  RegisterCommands(app);

  try {
    app.parse(argc, argv);
    return kExitSuccess;
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();  // a command chose its exit status and has said why
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
      return app.exit(e);  // --help or --version: prints to stdout
    }
    PrintError(ParseErrorMessage(app, e));
    fmt::print(stderr, "Run '{} --help' for usage.\n", CommandPath(FailingCommand(app)));
    return kExitUsageError;
  } catch (const std::invalid_argument& e) {
    PrintError(e.what());
    return kExitUsageError;
  } catch (const std::exception& e) {
    PrintError(e.what());
    return kExitInternalError;
  } catch (...) {
    PrintError("unknown internal error");
    return kExitInternalError;
  }
}

}  // namespace

bool AddCommand(int order, CommandRegistrar registrar) {
  Registry().emplace_back(order, registrar);
  return true;
}

void RegisterCommands(CLI::App& app) {
  auto entries = Registry();
  std::stable_sort(entries.begin(), entries.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& entry : entries) entry.second(app);
}

}  // namespace recap::cli

int main(int argc, char** argv) { return recap::cli::Run(argc, argv); }
