#include "recap/planner/input_file.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>
#include <utility>

namespace recap::planner {

InputError::InputError(std::string message, std::string source, int line, int column,
                       std::string key)
    : std::runtime_error(std::move(message)),
      source_(std::move(source)),
      line_(line),
      column_(column),
      key_(std::move(key)) {}

std::string ReadInputFile(const std::string& path, std::string_view what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("cannot open {} file '{}'", what, path), path, 0, 0, "");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(fmt::format("cannot read {} file '{}'", what, path), path, 0, 0, "");
  return text.str();
}

toml::table ParseToml(const std::string& text, const std::string& source_name) {
  try {
    return toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    const int line = static_cast<int>(e.source().begin.line);
    const int column = static_cast<int>(e.source().begin.column);
    throw InputError(
        fmt::format("{}:{}:{}: TOML syntax error: {}", source_name, line, column, e.description()),
        source_name, line, column, "");
  }
}

void FailAt(const std::string& source, const toml::node* where, const std::string& key,
            const std::string& message) {
  int line = 0, column = 0;
  if (where) {
    line = static_cast<int>(where->source().begin.line);
    column = static_cast<int>(where->source().begin.column);
  }
  throw InputError(fmt::format("{}:{}:{}: {}", source, line, column, message), source, line,
                   column, key);
}

}  // namespace recap::planner
