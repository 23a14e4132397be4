// Number formatting for the files recap writes (CSV, JSON, TOML, Markdown).
#pragma once

#include <string>

namespace recap::common {

// The shortest text that reads back as the same double (std::to_chars): "0.1", "1e-07",
// "12.5", "inf", "nan". Callers that want an empty cell or "NaN" for a missing value say so.
std::string FormatNumber(double value);
// The same text appended to `out`, without a temporary string: the CSV writers format tens
// of thousands of numbers a run, and most of them are longer than std::string's inline 15
// characters, so FormatNumber would allocate for each.
void AppendNumber(std::string& out, double value);

}  // namespace recap::common
