// Options that several commands take alike, so that their names, help and messages agree:
//
//   AddResultFolderOptions(cmd, opts->out, opts->force, opts->quiet,
//                          "Result folder (default: results/<scenario name>)");
//   AddProgressIntervalOption(cmd, opts->progress_interval);
//   CheckProgressInterval(opts.progress_interval);        // in the callback: > 0 or exit 2
//   AddRemovedRadianOption(cmd, "--noise-angle", opts->old_noise_angle);
//   RefuseRemovedRadianOption("--noise-angle", opts.old_noise_angle);  // exit 2 if given
#ifndef RECAP_CLI_OPTIONS_H_
#define RECAP_CLI_OPTIONS_H_

#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "commands.h"

namespace recap::cli {

// --out DIR (`out_help` says the default), --force and --quiet of a command that writes one
// result folder (common::ResultDirectory).
inline void AddResultFolderOptions(CLI::App* cmd, std::string& out, bool& force, bool& quiet,
                                   const std::string& out_help) {
  cmd->add_option("--out", out, out_help);
  cmd->add_flag("--force", force, "Replace the result folder if it exists");
  cmd->add_flag("--quiet", quiet, "Print nothing on success");
}

// --progress-interval S of a command that reports progress (batch.h's Progress).
inline void AddProgressIntervalOption(CLI::App* cmd, double& interval) {
  cmd->add_option("--progress-interval", interval,
                  "Seconds between progress lines when stderr is not a terminal")
      ->capture_default_str();
}

inline void CheckProgressInterval(double interval) {
  if (!(interval > 0)) {
    throw UsageError(fmt::format("--progress-interval {}: allowed > 0 [s]", interval));
  }
}

// An angle option of earlier versions that took radians (`name`, e.g. "--noise-angle"),
// replaced by `name`-deg: hidden from --help and refused with a message by
// RefuseRemovedRadianOption, never silently read as degrees.
inline void AddRemovedRadianOption(CLI::App* cmd, const std::string& name,
                                   std::vector<std::string>& values) {
  cmd->add_option(name, values)->group("");
}

inline void RefuseRemovedRadianOption(const std::string& name,
                                      const std::vector<std::string>& values) {
  if (values.empty()) return;
  throw UsageError(fmt::format(
      "{0} {1} is no longer accepted: it took radians, and every angle recap reads is in "
      "degrees now; use {0}-deg DEG ({0} 0.0087266 is {0}-deg 0.5)",
      name, values.front()));
}

}  // namespace recap::cli

#endif  // RECAP_CLI_OPTIONS_H_
