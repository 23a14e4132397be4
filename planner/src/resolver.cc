// How a document becomes a Scenario (ScenarioDocument::Build):
//   1. walk the TOML tables: every key must be a schema key or a table that holds some;
//   2. for each schema key take the document's value or the default, and check its type,
//      finiteness, range and array length;
//   3. cross-key checks of the schema (every chaser.links array has one entry per link);
//   4. throw every problem found so far at once, in file order;
//   5. fill a Scenario through the schema's setters (degrees -> radians), then let
//      Scenario::Check() check what needs the whole scenario (joint counts, centres of
//      mass within their links, the start geometry); its problem names the file key,
//      which locates it in the file.
// Source positions are recorded at parse time, and values set by Set/SetNumber remember
// that, so every message says where the offending value came from.
#include <algorithm>
#include <tuple>

#include "document.h"

namespace recap::planner::schema {

// Where the value of `key` (maybe "key[i]") came from.
Problem Resolver::At(const std::string& key, const std::string& message, bool key_position) const {
  Problem p{key, message, doc_.source, 0, 0, ""};
  const KeyRef ref = ParseKeyRef(key);
  for (const std::string& k : {key, ref.base}) {
    if (auto o = doc_.overrides.find(k); o != doc_.overrides.end()) {
      p.source = o->second.source;
      p.via = o->second.text;
      return p;
    }
  }
  for (const std::string& k : {key, ref.base}) {
    if (auto pos = doc_.positions.find(k); pos != doc_.positions.end()) {
      p.line = key_position ? pos->second.key_line : pos->second.value_line;
      p.column = key_position ? pos->second.key_column : pos->second.value_column;
      return p;
    }
  }
  // A per-arm links value that is not given came from the shared key.
  if (const KeySpec* spec = FindSpec(ref.base); spec && !spec->inherits.empty()) {
    const KeyRef shared{spec->inherits, ref.index, true};
    Problem q = At(shared.Display(), message, key_position);
    q.key = key;
    return q;
  }
  return p;
}

void Resolver::Add(Problem p) { problems_.push_back(std::move(p)); }

// Unknown keys and sections that are not tables.
void Resolver::CheckStructure() { Walk(doc_.root, ""); }

// The value of `spec` in file units: the document's, else the default. nullopt when the
// value is missing (a problem if `report_missing`) or has a problem.
std::optional<Value> Resolver::Resolve(const KeySpec& spec, bool report_missing) {
  const toml::node* node = doc_.Find(spec.key);
  if (!node) {
    if (spec.fallback) return spec.fallback;
    if (!spec.inherits.empty()) return Value(Absent{});
    const bool shared_links = IsSharedLinksKey(spec.key);
    const std::string leaf = LastSegment(spec.key);
    if (shared_links && doc_.Find(ArmLinksKey(0, leaf)) && doc_.Find(ArmLinksKey(1, leaf)))
      return Value(Absent{});
    if (report_missing) {
      const std::string alternative =
          shared_links ? fmt::format(", or give both {} and {}", ArmLinksKey(0, leaf),
                                     ArmLinksKey(1, leaf))
                       : "";
      Add(At(spec.key, fmt::format("missing required key '{}' ({}{}){}", spec.key,
                                   spec.description, UnitSuffix(spec), alternative)));
    }
    return std::nullopt;
  }
  return Parse(spec, spec.key, *node);
}

// Every links array of an arm (its own chaser.arm<k>_links key where given, else the
// shared chaser.links key) has one entry per link of that arm.
void Resolver::CheckLinkArrays(const std::vector<std::optional<Value>>& values) {
  std::set<std::string> reported;
  for (int arm = 0; arm < dynamics::kNumArms; ++arm) {
    // The key that gives arm `arm` its `leaf` array, and the array; null when unknown.
    const auto effective = [&](const std::string& leaf) -> std::pair<std::string, const Value*> {
      for (const std::string& key : {ArmLinksKey(arm, leaf), kSharedLinks + leaf}) {
        const std::optional<Value>& v = values[SchemaIndex(key)];
        if (!v) return {key, nullptr};
        if (!IsAbsent(*v)) return {key, &*v};
      }
      return {"", nullptr};
    };
    const auto [reference, lengths] = effective("length");
    if (!lengths) continue;
    const size_t n = std::get<std::vector<double>>(*lengths).size();
    for (const char* leaf : kLinkFields) {
      const auto [key, v] = effective(leaf);
      if (!v) continue;
      const size_t m = std::get<std::vector<double>>(*v).size();
      if (m == n || !reported.insert(key).second) continue;
      const std::string rule =
          IsSharedLinksKey(key) && IsSharedLinksKey(reference)
              ? std::string("every chaser.links array has one entry per link")
              : fmt::format(
                    "every links array of arm {} ({} where given, else {}) has one "
                    "entry per link",
                    arm + 1, ArmLinksKey(arm, "*"), kSharedLinks + "*");
      Add(At(key,
             fmt::format("{} has {} entries but {} has {}: {}", key, m, reference, n, rule)));
    }
  }
}

// A shared links key that both arms override is refused when nothing would use it: when
// it was set by an override (a sample that would change nothing), or when the per-arm
// keys are the file's own (a dead value). Overriding both arms from the command line
// over a file's shared table is fine.
void Resolver::CheckUnusedSharedLinks() {
  // The override ("key" or "key[i]") that set `key`, or "".
  const auto override_of = [&](const std::string& key) {
    for (const auto& [k, o] : doc_.overrides)
      if (ParseKeyRef(k).base == key) return k;
    return std::string();
  };
  const auto overridden = [&](const std::string& key) { return !override_of(key).empty(); };
  for (const char* leaf : kLinkFields) {
    const std::string shared = kSharedLinks + leaf;
    const std::string arm1 = ArmLinksKey(0, leaf);
    const std::string arm2 = ArmLinksKey(1, leaf);
    if (!doc_.Find(shared) || !doc_.Find(arm1) || !doc_.Find(arm2)) continue;
    if (overridden(shared) || !(overridden(arm1) || overridden(arm2))) {
      const std::string set_by = override_of(shared);
      Add(At(set_by.empty() ? shared : set_by,
             fmt::format("{} has no effect: both arms have their own ({} and {}); "
                         "remove it or set those",
                         shared, arm1, arm2)));
    }
  }
}

// Throws the problems as one InputError: the first (in file order) gives source, line,
// column and key; the message lists them all.
void Resolver::ThrowIfAny() {
  if (problems_.empty()) return;
  std::stable_sort(problems_.begin(), problems_.end(), [](const Problem& a, const Problem& b) {
    return std::make_tuple(a.Rank(), a.line, a.column) <
           std::make_tuple(b.Rank(), b.line, b.column);
  });
  std::string message;
  // Appended piecewise: GCC 12 reports a false -Wrestrict for "literal" + std::string&&.
  for (const Problem& p : problems_) {
    if (!message.empty()) message += '\n';
    message += p.Text();
  }
  const Problem& first = problems_.front();
  throw InputErrorAt(message, first.source, first.line, first.column, first.key);
}

void Resolver::Walk(const toml::table& table, const std::string& prefix) {
  for (auto&& [k, node] : table) {
    const std::string name = prefix + std::string(k.str());
    const bool plain = IsPlainKey(k.str());
    if (plain && FindSpec(name)) continue;
    if (plain && TableNames().count(name)) {
      if (const toml::table* t = node.as_table()) {
        Walk(*t, name + ".");
      } else {
        Add(At(name,
               fmt::format("{} must be a table ([{}] or {}.key = ...), not {}", name, name, name,
                           TypeName(node)),
               true));
      }
      continue;
    }
    // Descend into unknown tables so the message names a whole key ('targt.mass').
    if (const toml::table* t = node.as_table(); t && plain && !t->empty()) {
      Walk(*t, name + ".");
      continue;
    }
    const std::string shown = plain ? name : prefix + QuotedText(k.str());
    Add(At(name, fmt::format("unknown key '{}'{}", shown, KeySuggestion(name)), true));
  }
}

// `element`: the node is one entry of the key's array, so a number is expected.
std::optional<Value> Resolver::TypeProblem(const KeySpec& spec, const std::string& key,
                                 const toml::node& node, bool element) {
  const std::string expected = element ? "a number" + UnitSuffix(spec) : ExpectedText(spec);
  if (node.is_table()) {
    Add(At(key, fmt::format("{} is a table: expected {}", key, expected)));
  } else {
    Add(At(key, fmt::format("{} = {} is {}: expected {}", key, NodeText(node), TypeName(node),
                            expected)));
  }
  return std::nullopt;
}

// A problem message (if any) becomes a Problem; true when there was none.
bool Resolver::Accept(const std::string& key, const std::string& message) {
  if (message.empty()) return true;
  Add(At(key, message));
  return false;
}

std::optional<double> Resolver::ParseDouble(const KeySpec& spec, const std::string& key,
                                  const toml::node& node, bool element) {
  if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
  if (const auto* f = node.as_floating_point()) return f->get();
  TypeProblem(spec, key, node, element);
  return std::nullopt;
}

std::optional<Value> Resolver::Parse(const KeySpec& spec, const std::string& key,
                                     const toml::node& node) {
  switch (spec.kind) {
    case Kind::kNumber: {
      const std::optional<double> v = ParseDouble(spec, key, node);
      if (!v || !Accept(key, NumberProblem(spec, key, *v, 1.0))) return std::nullopt;
      return Value(*v);
    }
    case Kind::kInteger: {
      std::int64_t v = 0;
      if (const auto* i = node.as_integer()) {
        v = i->get();
      } else if (const auto* f = node.as_floating_point()) {
        const double d = f->get();
        // 2^63 is exact as a double; anything at or beyond it does not fit.
        if (!(std::isfinite(d) && d == std::floor(d) && std::abs(d) < 0x1p63)) {
          Add(At(key, fmt::format("{} = {} must be an integer", key, NumberText(d))));
          return std::nullopt;
        }
        v = static_cast<std::int64_t>(d);
      } else {
        return TypeProblem(spec, key, node);
      }
      if (!Accept(key, NumberProblem(spec, key, static_cast<double>(v), 1.0)))
        return std::nullopt;
      return Value(v);
    }
    case Kind::kBool:
      if (const auto* b = node.as_boolean()) return Value(b->get());
      return TypeProblem(spec, key, node);
    case Kind::kString:
    case Kind::kEnum: {
      const auto* s = node.as_string();
      if (!s) return TypeProblem(spec, key, node);
      if (!Accept(key, StringProblem(spec, key, s->get()))) return std::nullopt;
      return Value(s->get());
    }
    case Kind::kNumberArray: {
      const toml::array* a = node.as_array();
      if (!a) return TypeProblem(spec, key, node);
      if (!Accept(key, SizeProblem(spec, key, a->size(), NodeText(node)))) return std::nullopt;
      std::vector<double> values;
      bool ok = true;
      for (size_t i = 0; i < a->size(); ++i) {
        const std::string element = fmt::format("{}[{}]", key, i);
        const std::optional<double> v = ParseDouble(spec, element, *a->get(i), true);
        ok = v && Accept(element, NumberProblem(spec, element, *v, 1.0)) && ok;
        values.push_back(v.value_or(0.0));
      }
      if (!ok) return std::nullopt;
      return Value(values);
    }
  }
  return std::nullopt;
}

// Every key of the document in schema order, in file units; throws InputError on problems.
std::vector<Value> ResolveAll(const Impl& doc) {
  Resolver r(doc);
  r.CheckStructure();
  std::vector<std::optional<Value>> values;
  for (const KeySpec& spec : Schema()) values.push_back(r.Resolve(spec, true));
  r.CheckLinkArrays(values);
  r.CheckUnusedSharedLinks();
  r.ThrowIfAny();
  std::vector<Value> out;
  for (std::optional<Value>& v : values) out.push_back(std::move(*v));
  // The canonical form of the links, as FromScenario writes it: per field, the shared key
  // when both arms have the same array, else each arm's own.
  for (const char* leaf : kLinkFields) {
    Value& shared = out[SchemaIndex(kSharedLinks + leaf)];
    Value& arm1 = out[SchemaIndex(ArmLinksKey(0, leaf))];
    Value& arm2 = out[SchemaIndex(ArmLinksKey(1, leaf))];
    if (IsAbsent(arm1)) arm1 = shared;
    if (IsAbsent(arm2)) arm2 = shared;
    if (arm1 == arm2) {
      shared = std::move(arm1);
      arm1 = arm2 = Absent{};
    } else {
      shared = Absent{};
    }
  }
  return out;
}

Value ToScenarioUnits(const KeySpec& spec, Value v) {
  if (spec.scale == 1.0) return v;
  if (auto* d = std::get_if<double>(&v)) *d *= spec.scale;
  if (auto* a = std::get_if<std::vector<double>>(&v))
    for (double& x : *a) x *= spec.scale;
  return v;
}

Value ToFileUnits(const KeySpec& spec, Value v) {
  if (spec.scale == 1.0) return v;
  if (auto* d = std::get_if<double>(&v)) *d = FileUnits(*d, spec.scale);
  if (auto* a = std::get_if<std::vector<double>>(&v))
    for (double& x : *a) x = FileUnits(x, spec.scale);
  return v;
}

void InsertValue(toml::table& table, const std::string& leaf, const Value& value) {
  struct Visitor {
    toml::table& t;
    const std::string& k;
    void operator()(Absent) const {}
    void operator()(bool b) const { t.insert_or_assign(k, b); }
    void operator()(std::int64_t i) const { t.insert_or_assign(k, i); }
    void operator()(double d) const { t.insert_or_assign(k, d); }
    void operator()(const std::string& s) const { t.insert_or_assign(k, s); }
    void operator()(const std::vector<double>& a) const {
      toml::array arr;
      for (double x : a) arr.push_back(x);
      t.insert_or_assign(k, std::move(arr));
    }
  };
  std::visit(Visitor{table, leaf}, value);
}

nlohmann::json JsonValue(const Value& value) {
  struct Visitor {
    nlohmann::json operator()(Absent) const { return nullptr; }
    nlohmann::json operator()(bool b) const { return b; }
    nlohmann::json operator()(std::int64_t i) const { return i; }
    nlohmann::json operator()(double d) const { return d; }
    nlohmann::json operator()(const std::string& s) const { return s; }
    nlohmann::json operator()(const std::vector<double>& a) const { return a; }
  };
  return std::visit(Visitor{}, value);
}

}  // namespace recap::planner::schema
