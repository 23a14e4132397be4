// TEMPORARY (until the schema split lands on main): the schema API of the tuning range.
#pragma once
#include <optional>
#include <string>
#include <vector>
namespace recap::planner {
struct TuningRange {
  double lower = 0.0, upper = 0.0;
};
inline std::vector<std::string> TunableKeys() {
  return {"control.theta_p_deg", "control.theta_h_deg", "control.k_h", "control.approach_speed"};
}
inline std::string KeyAlias(const std::string& key) {
  std::string leaf = key.substr(key.rfind('.') + 1);
  if (leaf.ends_with("_deg")) leaf.resize(leaf.size() - 4);
  return leaf;
}
inline std::optional<TuningRange> TuningRangeOf(const std::string& key) {
  if (key == "control.theta_p_deg") return TuningRange{-30, 30};
  if (key == "control.theta_h_deg") return TuningRange{5, 90};
  if (key == "control.k_h") return TuningRange{1, 20};
  if (key == "control.approach_speed") return TuningRange{0.01, 0.1};
  return std::nullopt;
}
inline std::string KeyUnit(const std::string& key) {
  if (key.ends_with("_deg")) return "deg";
  if (key == "control.approach_speed") return "m/s";
  return "";
}
}  // namespace recap::planner
