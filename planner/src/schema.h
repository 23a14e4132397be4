// The scenario schema: one entry per key (name, type, unit, default or "required", allowed
// range, meaning). It is the only place a key is defined: documents (scenario_io.cc), their
// checks (resolver.cc), Scenario::Validate() (scenario.cc) and the key table of
// docs/scenarios.md all read it. Internal to planner; the table itself is in schema.cc.
#pragma once

#include <toml++/toml.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "recap/dynamics/model.h"
#include "recap/planner/scenario.h"
#include "recap/common/units.h"

namespace recap::planner::schema {

inline constexpr double kDeg = common::kDegToRad;

enum class Kind { kNumber, kInteger, kBool, kString, kEnum, kNumberArray };

// A resolved value in file units (degrees for *_deg keys).
// Absent: a per-arm links key that is not given (the arm takes the shared chaser.links
// value), or a shared chaser.links key that both arms give for themselves.
using Absent = std::monostate;
using Value = std::variant<Absent, bool, std::int64_t, double, std::string, std::vector<double>>;
inline bool IsAbsent(const Value& v) { return std::holds_alternative<Absent>(v); }

struct Bound {
  double value;
  bool exclusive;
};
constexpr Bound Gt(double v) { return {v, true}; }
constexpr Bound Ge(double v) { return {v, false}; }
constexpr Bound Lt(double v) { return {v, true}; }
constexpr Bound Le(double v) { return {v, false}; }

// Size of a kNumberArray key: exactly 2 ([x, y]-like), or one entry per link.
inline constexpr int kPair = 2;
inline constexpr int kPerLink = -1;

// Reads and writes one key of a Scenario in Scenario units (radians).
struct Access {
  std::function<void(Scenario&, const Value&)> set;
  std::function<Value(const Scenario&)> get;
};

struct KeySpec {
  std::string key;
  Kind kind = Kind::kNumber;
  std::string unit;  // "" when dimensionless
  bool required = false;
  std::optional<Value> fallback;  // the default, unless required
  std::optional<Bound> min;
  std::optional<Bound> max;
  // The default search box {lower, upper} of `recap tune` (file units; tuning/tuning.h);
  // none for keys that are not controller parameters.
  std::optional<std::pair<double, double>> tuning;
  std::string description;
  int size = 0;                      // kNumberArray only
  std::vector<std::string> choices;  // kEnum only
  double scale = 1.0;                // Scenario value = file value * scale
  // Per-arm links keys (chaser.arm1_links.mass): optional, no default; when not given the
  // arm has the value of this shared key (chaser.links.mass).
  std::string inherits;
  Access access;
};

const std::vector<KeySpec>& Schema();
// Index of a key of the schema (a programming error if there is none).
size_t SchemaIndex(std::string_view key);
const KeySpec* FindSpec(std::string_view key);  // nullptr for an unknown key
// "chaser" and "chaser.links" for "chaser.links.mass", etc.
const std::set<std::string>& TableNames();

// Link fields: one chaser.links table for both arms, or chaser.arm1_links and
// chaser.arm2_links where the arms differ.
inline constexpr std::array<const char*, 4> kLinkFields = {"length", "com", "mass", "inertia"};
inline const std::string kSharedLinks = "chaser.links.";
double dynamics::Link::*LinkMember(std::string_view leaf);
std::string ArmLinksKey(int arm, std::string_view leaf);  // "chaser.arm2_links.mass"
bool IsSharedLinksKey(std::string_view key);
bool SameLinkField(const Scenario& s, double dynamics::Link::*field);

// The file key of `field` ("length", "com", "mass" or "inertia") of arm `arm`'s links
// (0-based) in the file form of `scenario`: "chaser.links.mass" when both arms have the same
// array, else the arm's own, "chaser.arm2_links.mass".
std::string LinkFileKey(const Scenario& scenario, int arm, std::string_view field);

// The schema's range, type and array-size checks applied to a Scenario built in code (file
// units in the message): the first problem, or nullopt when every value is allowed.
std::optional<ScenarioProblem> CheckSchemaRanges(const Scenario& scenario);

// --- text (schema_text.cc): how keys and values are written in files and messages

size_t EditDistance(std::string_view a, std::string_view b);
// The candidate nearest to `word` within `max_distance` edits, or "".
std::string Nearest(std::string_view word, const std::vector<std::string>& candidates,
                    size_t max_distance);
std::string LastSegment(std::string_view key);
// " (did you mean 'target.mass'?)" or "".
std::string KeySuggestion(const std::string& name);
// Shortest text that reads back as the same double ("0.1", "-50", "1e-8").
std::string NumberText(double v);
// TOML needs a '.' or an exponent to make a float; "1" would read back as an integer.
std::string TomlFloat(double v);
std::string QuotedText(std::string_view s);
// How a value is written in a TOML file (and in messages and the docs).
std::string ValueText(const Value& value);
// A user's value as written (numbers in shortest form), for messages.
std::string NodeText(const toml::node& node);
std::string TypeName(const toml::node& node);  // "a string", "an integer", ...
std::string UnitSuffix(const KeySpec& spec);   // " [m]" or ""
std::string RangeText(const KeySpec& spec);    // "> 0 and <= 1"
std::string ChoicesText(const KeySpec& spec);
std::string ExpectedText(const KeySpec& spec);  // "a number [kg]", "one of ..."
std::string KindName(const KeySpec& spec);      // "number", "number[links]", ...
// A value between file units (degrees for *_deg keys) and Scenario units (radians);
// resolver.cc.
Value ToScenarioUnits(const KeySpec& spec, Value v);
Value ToFileUnits(const KeySpec& spec, Value v);
// A value of a Scenario (scale: its unit factor) back in file units, as short as exact.
double FileUnits(double internal, double scale);
// "" when `internal` (= file value * scale) is finite and within the key's bounds; else the
// message in file units.
std::string NumberProblem(const KeySpec& spec, const std::string& key, double internal,
                          double scale);
std::string StringProblem(const KeySpec& spec, const std::string& key, const std::string& s);
std::string SizeProblem(const KeySpec& spec, const std::string& key, size_t n,
                        const std::string& text);

// A key with an optional element index: "chaser.links.mass[2]".
struct KeyRef {
  std::string base;
  int index = -1;
  bool ok = true;
  std::string Display() const;
};
KeyRef ParseKeyRef(std::string_view text);
// A numeric key ("target.mass"), or an element of a number array ("chaser.links.mass[2]").
bool IsNumericSpec(const KeySpec& spec, const KeyRef& ref);

std::string Trim(std::string_view s);
bool IsPlainKey(std::string_view k);
std::vector<std::string> SplitKey(const std::string& key);  // "a.b.c" -> {"a", "b", "c"}

}  // namespace recap::planner::schema
