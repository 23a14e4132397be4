// Running gnuplot as a child process, with a timeout.
//
//   GnuplotOptions o;                      // o.program = "gnuplot", o.timeout_s = 60
//   RunGnuplot("fig9.gp", "report/figures", o);   // throws GnuplotError on any failure
//
// The script runs with `directory` as its working directory, so the scripts a report writes
// name their data and output files relative to figures/ and a user can rerun them there
// (`cd figures && gnuplot fig9-time-histories.gp`). gnuplot's stdin is /dev/null (a script
// error never leaves it waiting for input) and its stderr is captured for the message.
// A gnuplot that is not installed is reported as such, with the Debian package to install.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace recap::reports {

class GnuplotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct GnuplotOptions {
  std::string program = "gnuplot";  // looked up in PATH unless it contains a '/'
  double timeout_s = 60.0;          // the child is killed after this long
};

void RunGnuplot(const std::filesystem::path& script, const std::filesystem::path& directory,
                const GnuplotOptions& options);

// True when `program` can be started (searches PATH like execvp).
bool GnuplotAvailable(const std::string& program);

}  // namespace recap::reports
