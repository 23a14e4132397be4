// Reading the TOML input files (scenarios, studies) with one kind of diagnostic: an InputError
// whose message starts with "source:line:column: " and which names the key it concerns.
//
//   const std::string text = ReadInputFile(path, "study");   // InputError if unreadable
//   toml::table root = ParseToml(text, path);                // InputError on a syntax error
//   if (bad) FailAt(path, root.get("study"), "study", "...");  // throws, with the node's place
#pragma once

#include <toml++/toml.h>

#include <stdexcept>
#include <string>
#include <string_view>

namespace recap::planner {

// An error in user input: the file (or "--set"), line and column when known (0 otherwise)
// and the key it concerns ("" for syntax errors). what() is the full message, starting with
// "source:line:column: " and listing every problem found, one per line.
class InputError : public std::runtime_error {
 public:
  InputError(std::string message, std::string source, int line, int column, std::string key);
  const std::string& source() const { return source_; }
  int line() const { return line_; }
  int column() const { return column_; }
  const std::string& key() const { return key_; }

 private:
  std::string source_;
  int line_;
  int column_;
  std::string key_;
};

// The whole file as bytes; `what` names it in the error ("scenario", "study").
std::string ReadInputFile(const std::string& path, std::string_view what);

// The TOML document; a syntax error becomes "source:line:column: TOML syntax error: ...".
toml::table ParseToml(const std::string& text, const std::string& source_name);

// Throws InputError "source:line:column: message" at `where` (line and column 0 if null).
[[noreturn]] void FailAt(const std::string& source, const toml::node* where,
                         const std::string& key, const std::string& message);

}  // namespace recap::planner
