#include "recap/planner/input_file.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>
#include <utility>

namespace recap::planner {

common::ParseError InputErrorAt(const std::string& text, std::string source, int line,
                                int column, std::string key) {
  const std::string place = fmt::format("{}:{}:{}: ", source, line, column);
  std::string message = text.starts_with(place) ? text.substr(place.size()) : text;
  return common::ParseError({std::move(source), line, column, std::move(message), std::move(key)},
                            text);
}

std::string ReadInputFile(const std::string& path, std::string_view what) {
  // The message names the file itself: what() is the message alone.
  auto unreadable = [&](const char* verb) {
    const std::string message = fmt::format("cannot {} {} file '{}'", verb, what, path);
    return common::ParseError({path, 0, 0, message}, message);
  };
  std::ifstream in(path, std::ios::binary);
  if (!in) throw unreadable("open");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw unreadable("read");
  return text.str();
}

toml::table ParseToml(const std::string& text, const std::string& source_name) {
  try {
    return toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    const int line = static_cast<int>(e.source().begin.line);
    const int column = static_cast<int>(e.source().begin.column);
    throw InputErrorAt(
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
  throw InputErrorAt(fmt::format("{}:{}:{}: {}", source, line, column, message), source, line,
                     column, key);
}

}  // namespace recap::planner
