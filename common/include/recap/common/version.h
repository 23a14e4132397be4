// The program's version: the project version of the top CMakeLists.txt ("0.1.0"), written
// into summary.json (recap_version), tune.json, reports and `recap --version`.
#pragma once

namespace recap::common {

const char* RecapVersion();

}  // namespace recap::common
