// Reading the TOML input files (scenarios, studies) with one kind of diagnostic: an InputError
// (common::ParseError) whose message starts with "source:line:column: " and which names the
// key it concerns.
//
//   const std::string text = ReadInputFile(path, "study");   // InputError if unreadable
//   toml::table root = ParseToml(text, path);                // InputError on a syntax error
//   if (bad) FailAt(path, root.get("study"), "study", "...");  // throws, with the node's place
#pragma once

#include <toml++/toml.h>

#include <string>
#include <string_view>

#include "recap/common/diagnostics.h"

namespace recap::planner {

// An error in user input, the ParseError of every reader: source() is the file (or
// "--set"), line() and column() are 0 when unknown, key() is the key it concerns ("" for
// syntax errors). what() is the full message, starting with "source:line:column: " (or the
// --set it came from) and listing every problem found, one per line.
using InputError = common::ParseError;

// The InputError of the scenario and study readers: what() is `text`; its Diagnostic has
// `source`, `line`, `column`, `key` and as message `text` without its leading
// "source:line:column: " (the text as it is when it starts otherwise).
common::ParseError InputErrorAt(const std::string& text, std::string source, int line,
                                int column, std::string key);

// The whole file as bytes; `what` names it in the error ("scenario", "study").
std::string ReadInputFile(const std::string& path, std::string_view what);

// The TOML document; a syntax error becomes "source:line:column: TOML syntax error: ...".
toml::table ParseToml(const std::string& text, const std::string& source_name);

// Throws InputError "source:line:column: message" at `where` (line and column 0 if null).
[[noreturn]] void FailAt(const std::string& source, const toml::node* where,
                         const std::string& key, const std::string& message);

}  // namespace recap::planner
