// A message about a place in an input file: "scenarios/paper.toml:12:5: message".
//
// The readers of input (CSV here, observation logs in recap::estimation, the TOML readers
// of scenarios and studies and their --set, where it is called planner::InputError) say
// where a problem is with a Diagnostic, and throw it as a ParseError, a
// std::invalid_argument: a usage or input error, exit status 2 in the CLI (cli/commands.h),
// recap.InputError (a ValueError) in Python.
//
//   throw common::ParseError({"runs.csv", 3, 17, "a double quote inside an unquoted field"});
//   // what(): "runs.csv:3:17: a double quote inside an unquoted field"
//   throw common::ParseError({"--set", 0, 0, "unknown key 'x'", "x"}, "--set x=1: unknown key
//   'x'");
//   // what(): the text as given (a source named its own way, several problems one a line)
//
// Lines and columns count from 1; 0 means unknown and is left out of the text ("file:3: ..."
// without a column, "file: ..." without a line). Columns count bytes, as compilers and
// toml++ do, so a UTF-8 character before the place counts 2 to 4.
#pragma once

#include <stdexcept>
#include <string>

namespace recap::common {

struct Diagnostic {
  std::string file;  // as the user named it; "" when the text has no file
  int line = 0;      // 1-based; 0: unknown
  int column = 0;    // 1-based, in bytes; 0: unknown
  std::string message;
  std::string key = {};  // the scenario or study key it concerns; "" when none

  // "file:line:col", "file:line", "file", or "" (what is known of the place).
  std::string Where() const;
  // "file:line:col: message" (just the message when the place is unknown).
  std::string ToString() const;
};

// An input error at a place in a file: what() is the Diagnostic's ToString(), or `text`
// when given (the message as the reader words it, which may list every problem found).
class ParseError : public std::invalid_argument {
 public:
  explicit ParseError(Diagnostic diagnostic);
  ParseError(Diagnostic diagnostic, const std::string& text);
  const Diagnostic& diagnostic() const { return diagnostic_; }
  // The parts of diagnostic(): the source (a file, "--set"), line and column (0: unknown),
  // and the key it concerns.
  const std::string& source() const { return diagnostic_.file; }
  int line() const { return diagnostic_.line; }
  int column() const { return diagnostic_.column; }
  const std::string& key() const { return diagnostic_.key; }

 private:
  Diagnostic diagnostic_;
};

}  // namespace recap::common
