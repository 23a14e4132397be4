// Number formatting for the files recap writes (CSV, JSON, TOML, Markdown).
#pragma once

#include <string>

namespace recap::common {

// The shortest text that reads back as the same double (std::to_chars): "0.1", "1e-07",
// "12.5", "inf", "nan". Callers that want an empty cell or "NaN" for a missing value say so.
std::string FormatNumber(double value);

}  // namespace recap::common
