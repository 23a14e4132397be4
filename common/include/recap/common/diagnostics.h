// A message about a place in an input file: "scenarios/paper.toml:12:5: message".
//
// The readers of text files (CSV here, observation logs in recap::estimation; the TOML
// readers of scenarios and studies can report through the same type) say where a problem
// is with a Diagnostic, and throw it as a ParseError, a std::invalid_argument: a usage or
// input error, exit status 2 in the CLI (cli/commands.h), InputError-like in Python.
//
//   throw common::ParseError({"runs.csv", 3, 17, "a double quote inside an unquoted field"});
//   // what(): "runs.csv:3:17: a double quote inside an unquoted field"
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

  // "file:line:col", "file:line", "file", or "" (what is known of the place).
  std::string Where() const;
  // "file:line:col: message" (just the message when the place is unknown).
  std::string ToString() const;
};

// An input error at a place in a file: what() is the Diagnostic's ToString().
class ParseError : public std::invalid_argument {
 public:
  explicit ParseError(Diagnostic diagnostic);
  const Diagnostic& diagnostic() const { return diagnostic_; }

 private:
  Diagnostic diagnostic_;
};

}  // namespace recap::common
