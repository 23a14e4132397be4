// Scenario files: TOML in, a validated Scenario out (docs/scenarios.md has the key table).
//
// Usage:
//   ScenarioDocument doc = ScenarioDocument::FromFile("scenarios/paper-simulation.toml");
//   doc.Set("target.offset=0.015");           // a command-line override (--set)
//   doc.SetNumber("chaser.links.mass[2]", 11.5);  // a Monte-Carlo sample
//   Scenario scenario = doc.Build();           // throws InputError on any problem
//   summary["scenario"] = doc.ToJson();        // the resolved input, defaults filled in
//
// One schema (planner/src/schema.cc) defines every key: its type, unit, default or
// "required", allowed range and meaning. It drives parsing, validation, defaults, SetNumber
// and the key table of docs/scenarios.md (SchemaMarkdown()), so they cannot disagree.
//
// Pitfalls:
// - Keys ending in `_deg` (and `_deg_s`) are degrees (per second) in the file and in
//   Set/SetNumber/GetNumber, radians in Scenario.
// - A document is only checked completely by Build(). Set() and SetNumber() check the one
//   key they change (name, type, range), so a bad override fails early and names "--set";
//   cross-key checks (array lengths, geometry) wait for Build().
// - ToToml(), ToJson() and Hash() describe the resolved content (defaults filled in) and
//   throw InputError like Build() if the document has a key, type or range problem.
// - Hash() changes whenever a resolved value changes, including scenario.name; it does not
//   change with comments, key order or number spelling (1 vs 1.0 vs 1e0).
#pragma once

#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "recap/planner/input_file.h"  // InputError
#include "recap/planner/scenario.h"

namespace recap::planner {

namespace internal {
struct DocumentData;  // the toml::table and where each value came from
}  // namespace internal

// The parsed (not yet validated) contents of a scenario file plus overrides.
class ScenarioDocument {
 public:
  ScenarioDocument();  // empty: every key at its default, required keys missing
  ScenarioDocument(const ScenarioDocument& other);
  ScenarioDocument& operator=(const ScenarioDocument& other);
  ScenarioDocument(ScenarioDocument&&) noexcept;
  ScenarioDocument& operator=(ScenarioDocument&&) noexcept;
  ~ScenarioDocument();

  // Throw InputError for unreadable files and TOML syntax errors (with line:column).
  static ScenarioDocument FromFile(const std::string& path);
  static ScenarioDocument FromString(const std::string& text, const std::string& source_name);
  // Every key of `scenario` (which must have one tip radius for both arms and mirror-image
  // mounts, as files describe them; the arms' links may differ); throws
  // std::invalid_argument otherwise.
  static ScenarioDocument FromScenario(const Scenario& scenario);

  // "key=value" with the value in TOML syntax (1.5, [1, 2], "cvode", true; a string key
  // also takes a bare word: integrator.name=rk4). "key[i]=value" sets one element of a
  // number array. Checks the key, type and range now; source "--set".
  void Set(const std::string& assignment);
  // For sampling: `key` is a number or integer key, or "key[i]" for element i of a number
  // array key (an integer key needs an integral value). Checks key and range now.
  void SetNumber(const std::string& key, double value);
  // The value in file units (degrees for *_deg keys); default values count. Throws
  // InputError for a key that is not numeric or a required key that is not set.
  double GetNumber(const std::string& key) const;
  bool IsNumericKey(const std::string& key) const;
  // A numeric key that takes integers only (control.noise_seed, integrator.max_order, ...).
  bool IsIntegerKey(const std::string& key) const;

  // Every key checked (unknown keys with the nearest valid one suggested, types, ranges,
  // array lengths, missing required keys, non-finite numbers), then Scenario::Validate().
  // Throws InputError naming source, line, column, key, value and the allowed range.
  Scenario Build() const;

  std::string ToToml() const;     // resolved, defaults filled in; FromString(ToToml()) loads it
  nlohmann::json ToJson() const;  // the same content: {"target": {"mass": 50, ...}, ...}
  std::string Hash() const;       // 16 hex digits, FNV-1a 64 of the canonical resolved content

  const std::string& source_name() const;

 private:
  std::unique_ptr<internal::DocumentData> impl_;
};

// The key table of docs/scenarios.md (Markdown), generated from the schema: key, type, unit,
// default, allowed range (with the tuning range), meaning.
std::string SchemaMarkdown();

// The default search range of a key for `recap tune` (tuning/tuning.h), in file units: the
// schema's "tuned in" of docs/scenarios.md. Only the controller's parameters have one.
struct TuningRange {
  double lower = 0.0, upper = 0.0;
};
std::optional<TuningRange> TuningRangeOf(std::string_view key);  // none: unknown or no range
// The keys with a tuning range, in schema order: control.theta_p_deg, control.theta_h_deg, ...
std::vector<std::string> TunableKeys();
// A key's short name: its last segment without a `_deg` suffix (control.theta_h_deg ->
// theta_h), the alias `recap tune` accepts for the keys with a tuning range.
std::string KeyAlias(std::string_view key);
// The unit of a key ("deg", "m/s", "" when dimensionless; key[i] gives the array key's).
// Throws InputError for an unknown key.
std::string KeyUnit(std::string_view key);

}  // namespace recap::planner
