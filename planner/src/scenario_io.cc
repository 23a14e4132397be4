#include "recap/planner/scenario_io.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <utility>

#include "document.h"
#include "schema.h"

namespace recap::planner {

using namespace schema;  // this file is the schema's public face

namespace {

// The spec for `ref`, or an InputError naming the nearest key (from `source`).
const KeySpec& SpecOrThrow(const KeyRef& ref, const std::string& shown, const std::string& source,
                           const std::string& via) {
  if (!ref.ok) {
    throw InputErrorAt(
        fmt::format("{}: '{}' is not a key: expected name or name[index]", via, shown), source,
        0, 0, shown);
  }
  const KeySpec* spec = FindSpec(ref.base);
  if (!spec && TableNames().count(ref.base)) {
    std::string keys;
    for (const KeySpec& k : Schema()) {
      if (k.key.rfind(ref.base + ".", 0) != 0) continue;
      if (!keys.empty()) keys += ", ";
      keys += k.key;
    }
    throw InputErrorAt(
        fmt::format("{}: {} is a table, not a key: set one of {}", via, ref.base, keys), source, 0,
        0, ref.base);
  }
  if (!spec) {
    throw InputErrorAt(
        fmt::format("{}: unknown key '{}'{}", via, ref.base, KeySuggestion(ref.base)), source, 0,
        0, ref.base);
  }
  return *spec;
}

void ThrowNotNumeric(const KeySpec& spec, const KeyRef& ref, const std::string& source,
                     const std::string& via) {
  std::string hint;
  if (spec.kind == Kind::kNumberArray) {
    hint = fmt::format(": it is an array, use {}[i]", ref.base);
  } else if (ref.index >= 0 && (spec.kind == Kind::kNumber || spec.kind == Kind::kInteger)) {
    hint = fmt::format(": it is not an array, use {}", ref.base);
  } else {
    hint = fmt::format(": it is a {}", KindName(spec));
  }
  throw InputErrorAt(fmt::format("{}: {} is not a numeric key{}", via, ref.Display(), hint), source,
                     0, 0, ref.Display());
}

// Element `ref.index` of the array `spec` in `doc` (the default array if the key is unset),
// replaced by `value`. `element_source` names the value in messages.
void SetElement(Impl& doc, const KeySpec& spec, const KeyRef& ref, toml::node&& value,
                const std::string& source, const std::string& via) {
  toml::table& parent = doc.Parent(spec.key, source);
  const std::string leaf = LastSegment(spec.key);
  toml::node* node = parent.get(leaf);
  if (!node) {
    // An arm's own links array starts as a copy of the shared one.
    const toml::node* shared = spec.inherits.empty() ? nullptr : doc.Find(spec.inherits);
    if (shared && shared->is_array()) {
      parent.insert_or_assign(leaf, *shared->as_array());
    } else if (spec.fallback) {
      InsertValue(parent, leaf, *spec.fallback);
    } else if (IsSharedLinksKey(spec.key) && doc.Find(ArmLinksKey(0, leaf)) &&
               doc.Find(ArmLinksKey(1, leaf))) {
      throw InputErrorAt(fmt::format("{}: {} is not set: both arms have their own ({} and {}); "
                                     "set those",
                                     via, spec.key, ArmLinksKey(0, leaf), ArmLinksKey(1, leaf)),
                         source, 0, 0, ref.Display());
    } else {
      throw InputErrorAt(fmt::format("{}: {} is not set, so element {} cannot be changed: set "
                                     "the whole array",
                                     via, spec.key, ref.index),
                         source, 0, 0, ref.Display());
    }
    node = parent.get(leaf);
  }
  toml::array* array = node->as_array();
  if (!array) {
    throw InputErrorAt(fmt::format("{}: {} = {} is not an array", via, spec.key, NodeText(*node)),
                       source, 0, 0, ref.Display());
  }
  if (static_cast<size_t>(ref.index) >= array->size()) {
    throw InputErrorAt(fmt::format("{}: index {} is out of range: {} has {} entries", via,
                                   ref.index, spec.key, array->size()),
                       source, 0, 0, ref.Display());
  }
  array->replace(array->cbegin() + ref.index, std::move(value));
}

// Set() and SetNumber() check the changed key with the file rules before committing.
void CheckOne(const Impl& doc, const KeySpec& spec) {
  Resolver r(doc);
  r.Resolve(spec, false);
  r.ThrowIfAny();
}

void RecordOverride(Impl& doc, const KeyRef& ref, Impl::Override o) {
  if (ref.index < 0) {
    const std::string prefix = ref.base + "[";
    for (auto it = doc.overrides.begin(); it != doc.overrides.end();) {
      it = it->first.rfind(prefix, 0) == 0 ? doc.overrides.erase(it) : std::next(it);
    }
  }
  doc.overrides[ref.Display()] = std::move(o);
}

// "" or the first reason why `s` cannot be written as a scenario file.
std::string UnrepresentableReason(const Scenario& s) {
  // Links may differ between the arms (chaser.arm1_links, chaser.arm2_links); the tip
  // radius and the mount are one key for both.
  const dynamics::Arm& a = s.model.robot.arms[0];
  const dynamics::Arm& b = s.model.robot.arms[1];
  if (a.tip_radius != b.tip_radius) return "the arms have different tip radii";
  if (a.mount.x() != -b.mount.x() || a.mount.y() != b.mount.y())
    return "the mounts are not mirror images (-s, h) and (s, h)";
  return "";
}

}  // namespace

// ---------------------------------------------------------------------------------------

ScenarioDocument::ScenarioDocument() : impl_(std::make_unique<Impl>()) {
  impl_->source = "<empty>";
}
ScenarioDocument::ScenarioDocument(const ScenarioDocument& other)
    : impl_(std::make_unique<Impl>(*other.impl_)) {}
ScenarioDocument& ScenarioDocument::operator=(const ScenarioDocument& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
ScenarioDocument::ScenarioDocument(ScenarioDocument&&) noexcept = default;
ScenarioDocument& ScenarioDocument::operator=(ScenarioDocument&&) noexcept = default;
ScenarioDocument::~ScenarioDocument() = default;

const std::string& ScenarioDocument::source_name() const { return impl_->source; }

ScenarioDocument ScenarioDocument::FromFile(const std::string& path) {
  return FromString(ReadInputFile(path, "scenario"), path);
}

ScenarioDocument ScenarioDocument::FromString(const std::string& text,
                                              const std::string& source_name) {
  ScenarioDocument doc;
  doc.impl_->source = source_name;
  doc.impl_->root = ParseToml(text, source_name);
  doc.impl_->RecordPositions(doc.impl_->root, "");
  return doc;
}

ScenarioDocument ScenarioDocument::FromScenario(const Scenario& scenario) {
  if (std::string why = UnrepresentableReason(scenario); !why.empty())
    throw std::invalid_argument("scenario '" + scenario.name + "' has no file form: " + why);
  ScenarioDocument doc;
  doc.impl_->source = "scenario '" + scenario.name + "'";
  for (const KeySpec& spec : Schema()) {
    const Value v = spec.access.get(scenario);
    if (IsAbsent(v)) continue;
    InsertValue(doc.impl_->Parent(spec.key, doc.impl_->source), LastSegment(spec.key),
                ToFileUnits(spec, v));
  }
  return doc;
}

void ScenarioDocument::Set(const std::string& assignment) {
  const std::string source = "--set";
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) {
    throw InputErrorAt(
        fmt::format("--set {}: expected key=value, e.g. --set target.offset=0.015", assignment),
        source, 0, 0, "");
  }
  const std::string key = Trim(assignment.substr(0, eq));
  const std::string text = Trim(assignment.substr(eq + 1));
  if (key.empty()) {
    throw InputErrorAt(fmt::format("--set {}: the key before '=' is empty; expected key=value, "
                                   "e.g. --set target.offset=0.015",
                                   assignment),
                       source, 0, 0, "");
  }
  const std::string via = fmt::format("--set {}={}", key, text);
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec& spec = SpecOrThrow(ref, key, source, via);

  // The value in TOML syntax; a string key also takes a bare word (integrator.name=rk4).
  toml::table parsed;
  const toml::node* node = nullptr;
  try {
    parsed = toml::parse("value = " + text, source);
    if (parsed.size() == 1) node = parsed.get("value");
  } catch (const toml::parse_error&) {
    node = nullptr;
  }
  const bool string_key = spec.kind == Kind::kString || spec.kind == Kind::kEnum;
  if (string_key && ref.index < 0 && (!node || !node->is_string()) &&
      text.find_first_of("\"'\n") == std::string::npos) {
    parsed = toml::table{};
    parsed.insert_or_assign("value", text);
    node = parsed.get("value");
  }
  if (!node) {
    throw InputErrorAt(fmt::format("{}: cannot read '{}' as a TOML value (numbers: 1.5, arrays: "
                                   "[1, 2], strings: \"text\", booleans: true)",
                                   via, text),
                       source, 0, 0, ref.Display());
  }

  Impl next = *impl_;
  if (ref.index >= 0) {
    if (spec.kind != Kind::kNumberArray) {
      throw InputErrorAt(
          fmt::format("{}: {} is not an array, write --set {}=value", via, spec.key, spec.key),
          source, 0, 0, ref.Display());
    }
    if (!node->is_number()) {
      throw InputErrorAt(fmt::format("{}: {} = {} is {}: expected a number{}", via, ref.Display(),
                                     NodeText(*node), TypeName(*node), UnitSuffix(spec)),
                         source, 0, 0, ref.Display());
    }
    SetElement(next, spec, ref, std::move(*parsed.get("value")), source, via);
  } else {
    next.Parent(spec.key, source)
        .insert_or_assign(LastSegment(spec.key), std::move(*parsed.get("value")));
  }
  RecordOverride(next, ref, {source, via});
  CheckOne(next, spec);
  *impl_ = std::move(next);
}

void ScenarioDocument::SetNumber(const std::string& key, double value) {
  const std::string source = "SetNumber";
  const std::string via = fmt::format("SetNumber({}, {})", key, NumberText(value));
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec& spec = SpecOrThrow(ref, key, source, via);
  if (!IsNumericSpec(spec, ref)) ThrowNotNumeric(spec, ref, source, via);

  Impl next = *impl_;
  if (spec.kind == Kind::kInteger) {
    if (!(std::isfinite(value) && value == std::floor(value) && std::abs(value) < 0x1p63)) {
      throw InputErrorAt(fmt::format("{}: {} = {} must be an integer", via, key, NumberText(value)),
                         source, 0, 0, key);
    }
    next.Parent(spec.key, source)
        .insert_or_assign(LastSegment(spec.key), static_cast<std::int64_t>(value));
  } else if (ref.index >= 0) {
    SetElement(next, spec, ref, toml::value<double>(value), source, via);
  } else {
    next.Parent(spec.key, source).insert_or_assign(LastSegment(spec.key), value);
  }
  RecordOverride(next, ref, {source, via});
  CheckOne(next, spec);
  *impl_ = std::move(next);
}

double ScenarioDocument::GetNumber(const std::string& key) const {
  const std::string via = "GetNumber(" + key + ")";
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec& spec = SpecOrThrow(ref, key, impl_->source, via);
  if (!IsNumericSpec(spec, ref)) ThrowNotNumeric(spec, ref, impl_->source, via);
  Resolver r(*impl_);
  std::optional<Value> v = r.Resolve(spec, true);
  // An arm without its own links key has the shared one.
  if (v && IsAbsent(*v) && !spec.inherits.empty()) v = r.Resolve(*FindSpec(spec.inherits), true);
  r.ThrowIfAny();
  if (IsAbsent(*v)) {
    const std::string leaf = LastSegment(spec.key);
    throw InputErrorAt(fmt::format("{}: {} is not set: both arms have their own ({} and {})", via,
                                   spec.key, ArmLinksKey(0, leaf), ArmLinksKey(1, leaf)),
                       impl_->source, 0, 0, key);
  }
  if (const auto* d = std::get_if<double>(&*v)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&*v)) return static_cast<double>(*i);
  const auto& a = std::get<std::vector<double>>(*v);
  if (static_cast<size_t>(ref.index) >= a.size()) {
    throw InputErrorAt(fmt::format("{}: index {} is out of range: {} has {} entries", via,
                                   ref.index, spec.key, a.size()),
                       impl_->source, 0, 0, key);
  }
  return a[ref.index];
}

bool ScenarioDocument::IsNumericKey(const std::string& key) const {
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec* spec = ref.ok ? FindSpec(ref.base) : nullptr;
  if (!spec || !IsNumericSpec(*spec, ref)) return false;
  if (ref.index < 0) return true;
  Resolver r(*impl_);
  std::optional<Value> v = r.Resolve(*spec, false);
  if (v && IsAbsent(*v) && !spec->inherits.empty()) v = r.Resolve(*FindSpec(spec->inherits), false);
  return v && !IsAbsent(*v) &&
         static_cast<size_t>(ref.index) < std::get<std::vector<double>>(*v).size();
}

bool ScenarioDocument::IsIntegerKey(const std::string& key) const {
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec* spec = ref.ok ? FindSpec(ref.base) : nullptr;
  return spec && spec->kind == Kind::kInteger;
}

Scenario ScenarioDocument::Build() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  Scenario s;
  for (size_t i = 0; i < values.size(); ++i) {
    const KeySpec& spec = Schema()[i];
    spec.access.set(s, ToScenarioUnits(spec, values[i]));
  }
  if (const std::optional<ScenarioProblem> problem = s.Check()) {
    const Problem p = problem->key.empty()
                          ? Problem{"", problem->message, impl_->source, 0, 0, ""}
                          : Resolver(*impl_).At(problem->key, problem->message);
    throw InputErrorAt(p.Text(), p.source, p.line, p.column, problem->key);
  }
  return s;
}

std::string ScenarioDocument::ToToml() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  std::string out = "# The resolved scenario: every key, with defaults filled in.\n";
  std::string table;
  for (size_t i = 0; i < values.size(); ++i) {
    const KeySpec& spec = Schema()[i];
    if (IsAbsent(values[i])) continue;
    const size_t dot = spec.key.rfind('.');
    if (const std::string t = spec.key.substr(0, dot); t != table) {
      out += "\n[" + t + "]\n";
      table = t;
    }
    std::string line = spec.key.substr(dot + 1) + " = " + ValueText(values[i]);
    if (!spec.unit.empty()) line += "  # " + spec.unit;
    out += line + "\n";
  }
  return out;
}

nlohmann::json ScenarioDocument::ToJson() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  nlohmann::json out = nlohmann::json::object();
  for (size_t i = 0; i < values.size(); ++i) {
    if (IsAbsent(values[i])) continue;
    const std::vector<std::string> parts = SplitKey(Schema()[i].key);
    nlohmann::json* object = &out;
    for (size_t j = 0; j + 1 < parts.size(); ++j) object = &(*object)[parts[j]];
    (*object)[parts.back()] = JsonValue(values[i]);
  }
  return out;
}

std::string ScenarioDocument::Hash() const {
  const std::vector<Value> values = ResolveAll(*impl_);
  std::uint64_t hash = 14695981039346656037ull;  // FNV-1a 64
  for (size_t i = 0; i < values.size(); ++i) {
    if (IsAbsent(values[i])) continue;  // so files without per-arm links keep their hash
    for (const char c : Schema()[i].key + "=" + ValueText(values[i]) + "\n") {
      hash ^= static_cast<unsigned char>(c);
      hash *= 1099511628211ull;
    }
  }
  return fmt::format("{:016x}", hash);
}

std::optional<TuningRange> TuningRangeOf(std::string_view key) {
  const KeySpec* spec = FindSpec(key);
  if (!spec || !spec->tuning) return std::nullopt;
  return TuningRange{spec->tuning->first, spec->tuning->second};
}

std::vector<std::string> TunableKeys() {
  std::vector<std::string> keys;
  for (const KeySpec& spec : Schema())
    if (spec.tuning) keys.push_back(spec.key);
  return keys;
}

std::string KeyAlias(std::string_view key) {
  std::string leaf(key.substr(key.rfind('.') + 1));
  if (leaf.ends_with("_deg")) leaf.resize(leaf.size() - 4);
  return leaf;
}

std::string KeyUnit(std::string_view key) {
  const KeyRef ref = ParseKeyRef(key);
  const KeySpec* spec = ref.ok ? FindSpec(ref.base) : nullptr;
  if (!spec) throw InputErrorAt(fmt::format("unknown key '{}'", key), "", 0, 0, std::string(key));
  return spec->unit;
}

}  // namespace recap::planner
