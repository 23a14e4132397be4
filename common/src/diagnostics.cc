#include "recap/common/diagnostics.h"

namespace recap::common {

std::string Diagnostic::Where() const {
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "x" + std::string.
  std::string where = file;
  if (line > 0) {
    where += where.empty() ? "line " : ":";
    where += std::to_string(line);
    if (column > 0) {
      where += ':';
      where += std::to_string(column);
    }
  }
  return where;
}

std::string Diagnostic::ToString() const {
  std::string text = Where();
  if (text.empty()) return message;
  text += ": ";
  text += message;
  return text;
}

ParseError::ParseError(Diagnostic diagnostic)
    : std::invalid_argument(diagnostic.ToString()), diagnostic_(std::move(diagnostic)) {}

ParseError::ParseError(Diagnostic diagnostic, const std::string& text)
    : std::invalid_argument(text), diagnostic_(std::move(diagnostic)) {}

}  // namespace recap::common
