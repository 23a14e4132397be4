// The subcommands of the `recap` executable, and how they report failure.
//
// Adding a subcommand `xxx`: write cli/xxx_command.cc (cli/CMakeLists.txt picks up every
// cli/*_command.cc) with
//
//        void RegisterXxx(CLI::App& app) {
//          CLI::App* cmd = app.add_subcommand("xxx", "One line that `recap --help` shows");
//          auto opts = std::make_shared<XxxOptions>();   // outlives this function
//          cmd->add_option("SCENARIO", opts->scenario, "...")->required();
//          cmd->callback([opts] { RunXxx(*opts); });
//        }
//        RECAP_COMMAND(30, RegisterXxx);   // 30: its place in `recap --help`
//
// No other file changes: the command registers itself before main() runs. Places in use:
// simulate 10, tune 20, estimate 30, montecarlo 40, report 50, bench 60, version 90.
//
// The callback runs inside CLI::App::parse(); main() turns what it throws into an exit status:
//
//   status  meaning                         raised by
//   0       success (also --help, --version)
//   1       internal error                  any other exception (a bug, an I/O failure, ...)
//   2       usage or input error            CLI11 parse errors (unknown option or command,
//                                           missing or malformed argument), UsageError,
//                                           std::invalid_argument (libraries signal bad user
//                                           input with it or a type derived from it)
//   3       estimate: the fit did not       `recap estimate` (its files are written, with
//           converge                        outcome "not_converged" and no numbers)
//
// An error prints "recap: error: <message>" on stderr. A command that needs another status
// without a message (e.g. "the benchmark missed its target") throws CLI::RuntimeError(status).
// A simulation that does not capture the target is a result, not an error: it exits 0.
//
// Flags and global state live here in cli/ only; libraries take option structs.
#ifndef RECAP_CLI_COMMANDS_H_
#define RECAP_CLI_COMMANDS_H_

#include <stdexcept>
#include <string>

namespace CLI {
class App;
}  // namespace CLI

namespace recap::cli {

inline constexpr int kExitSuccess = 0;
inline constexpr int kExitInternalError = 1;
inline constexpr int kExitUsageError = 2;
inline constexpr int kExitNotConverged = 3;  // recap estimate: no start converged

// A usage or input error found by a command (exit status 2). The message should name the
// argument, file, key or value at fault and what is allowed.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

using CommandRegistrar = void (*)(CLI::App&);
// Adds a subcommand to the registry; `order` is its place in `recap --help`. Use RECAP_COMMAND.
bool AddCommand(int order, CommandRegistrar registrar);
// Registers every command in the registry with `app`, in order.
void RegisterCommands(CLI::App& app);

// How this executable was compiled with profile feedback (CMake's RECAP_PGO, set by
// scripts/build-pgo): "off", or "instrumented ..." / "optimised with a profile ..." naming it.
inline std::string ProfileGuidedOptimisation() {
  const std::string mode = RECAP_PGO_MODE;
  if (mode == "GENERATE") return "instrumented (RECAP_PGO=GENERATE: runs write a profile)";
  if (mode == "USE") return "optimised with a profile (RECAP_PGO=USE)";
  return "off";
}

#define RECAP_COMMAND(order, registrar) \
  [[maybe_unused]] static const bool recap_command_##registrar = \
      ::recap::cli::AddCommand(order, registrar)

}  // namespace recap::cli

#endif  // RECAP_CLI_COMMANDS_H_
