// Text helpers the report checks share (report_checks.cc, latex_checks.cc).
#pragma once

#include <cctype>
#include <string>

namespace recap::reports::testing::text {

inline bool IsSpace(char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; }

inline std::string Trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && IsSpace(s[a])) ++a;
  while (b > a && IsSpace(s[b - 1])) --b;
  return s.substr(a, b - a);
}

// Text around position `p`, on one line, for messages.
inline std::string Context(const std::string& s, size_t p) {
  const size_t a = p > 40 ? p - 40 : 0;
  std::string c = s.substr(a, 100);
  for (char& ch : c) {
    if (ch == '\n' || ch == '\r') ch = ' ';
  }
  return c;
}

}  // namespace recap::reports::testing::text
