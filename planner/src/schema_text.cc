// How scenario keys and values are written: in files (TOML), in messages and in the docs.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <sstream>

#include "recap/planner/scenario_io.h"
#include "schema.h"

namespace recap::planner {
namespace schema {

size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string Nearest(std::string_view word, const std::vector<std::string>& candidates,
                    size_t max_distance) {
  std::string best;
  size_t best_distance = max_distance + 1;
  for (const std::string& c : candidates) {
    const size_t d = EditDistance(word, c);
    if (d < best_distance) {
      best = c;
      best_distance = d;
    }
  }
  return best;
}

std::string LastSegment(std::string_view key) {
  const size_t dot = key.rfind('.');
  return std::string(dot == std::string_view::npos ? key : key.substr(dot + 1));
}

// " (did you mean 'target.mass'?)" or "".
std::string KeySuggestion(const std::string& name) {
  std::vector<std::string> keys;
  for (const KeySpec& spec : Schema()) keys.push_back(spec.key);
  std::vector<std::string> all = keys;
  all.insert(all.end(), TableNames().begin(), TableNames().end());
  const auto quote = [](const std::string& k) { return " (did you mean '" + k + "'?)"; };
  // A typo: target.mas for target.mass.
  if (std::string k = Nearest(name, all, 1); !k.empty()) return quote(k);
  // The right name in the wrong table (control.kp for chaser.servo.kp) beats a near miss in
  // the right table (control.k_h).
  const std::string leaf = LastSegment(name);
  std::vector<std::string> same_leaf;
  for (const std::string& k : keys)
    if (LastSegment(k) == leaf) same_leaf.push_back(k);
  if (same_leaf.size() == 1) return quote(same_leaf[0]);
  // A forgotten unit suffix: control.theta_h for control.theta_h_deg.
  for (const std::string& k : keys)
    if (k.rfind(name + "_", 0) == 0) return quote(k);
  if (std::string k = Nearest(name, all, std::max<size_t>(2, name.size() / 4)); !k.empty())
    return quote(k);
  return "";
}

// Shortest text that reads back as the same double ("0.1", "-50", "1e-8").
std::string NumberText(double v) {
  std::string t = fmt::format("{}", v);
  // fmt writes "1e-08"; the exponent's leading zeros carry nothing.
  if (const size_t e = t.find('e'); e != std::string::npos) {
    size_t digits = e + 1;
    if (digits < t.size() && (t[digits] == '-' || t[digits] == '+')) ++digits;
    while (digits + 1 < t.size() && t[digits] == '0') t.erase(digits, 1);
  }
  return t;
}

// TOML needs a '.' or an exponent to make a float; "1" would read back as an integer.
std::string TomlFloat(double v) {
  std::string t = NumberText(v);
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
  return t;
}

std::string QuotedText(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          out += fmt::format("\\u{:04X}", static_cast<unsigned char>(c));
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// How a value is written in a TOML file (and in messages and the docs).
std::string ValueText(const Value& value) {
  struct Visitor {
    std::string operator()(Absent) const { return ""; }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return fmt::format("{}", i); }
    std::string operator()(double d) const { return TomlFloat(d); }
    std::string operator()(const std::string& s) const { return QuotedText(s); }
    std::string operator()(const std::vector<double>& a) const {
      std::string out = "[";
      for (size_t i = 0; i < a.size(); ++i) {
        if (i) out += ", ";
        out += TomlFloat(a[i]);
      }
      return out + "]";
    }
  };
  return std::visit(Visitor{}, value);
}

// A user's value as written (numbers in shortest form), for messages.
std::string NodeText(const toml::node& node) {
  if (const auto* i = node.as_integer()) return fmt::format("{}", i->get());
  if (const auto* f = node.as_floating_point()) return NumberText(f->get());
  if (const auto* b = node.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* s = node.as_string()) return QuotedText(s->get());
  if (const auto* a = node.as_array()) {
    std::string out = "[";
    for (size_t i = 0; i < a->size(); ++i) {
      if (i) out += ", ";
      out += NodeText(*a->get(i));
    }
    return out + "]";
  }
  if (node.is_table()) return "{...}";
  std::ostringstream os;  // dates and times
  node.visit([&os](const auto& n) { os << n; });
  return os.str();
}

std::string TypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    default:
      return "a date or time";
  }
}

std::string UnitSuffix(const KeySpec& spec) {
  return spec.unit.empty() ? "" : " [" + spec.unit + "]";
}

std::string RangeText(const KeySpec& spec) {
  const auto side = [](const Bound& b, const char* strict, const char* loose) {
    return fmt::format("{} {}", b.exclusive ? strict : loose, NumberText(b.value));
  };
  if (spec.min && spec.max)
    return side(*spec.min, ">", ">=") + " and " + side(*spec.max, "<", "<=");
  if (spec.min) return side(*spec.min, ">", ">=");
  if (spec.max) return side(*spec.max, "<", "<=");
  return "any finite value";
}

std::string ChoicesText(const KeySpec& spec) {
  std::string out;
  for (size_t i = 0; i < spec.choices.size(); ++i) {
    if (i) out += ", ";
    out += QuotedText(spec.choices[i]);
  }
  return out;
}

std::string ExpectedText(const KeySpec& spec) {
  switch (spec.kind) {
    case Kind::kNumber:
      return "a number" + UnitSuffix(spec);
    case Kind::kInteger:
      return "an integer";
    case Kind::kBool:
      return "true or false";
    case Kind::kString:
      return "a string in quotes";
    case Kind::kEnum:
      return "one of " + ChoicesText(spec);
    case Kind::kNumberArray:
      return (spec.size == kPair
                  ? std::string("an array of 2 numbers")
                  : fmt::format("an array of {} to {} numbers, one per link",
                                dynamics::kMinLinksPerArm, dynamics::kMaxLinksPerArm)) +
             UnitSuffix(spec);
  }
  return "";
}

// A value of a Scenario (scale: its unit factor) back in file units, as short as exact.
double FileUnits(double internal, double scale) {
  if (scale == 1.0) return internal;
  const double plain = internal / scale;
  for (int digits = 12; digits <= 17; ++digits) {
    const std::string text = fmt::format("{:.{}g}", plain, digits);
    double candidate = 0.0;
    std::from_chars(text.data(), text.data() + text.size(), candidate);
    if (candidate * scale == internal) return candidate;
  }
  return plain;
}

// "" when `internal` (= file value * scale) is finite and within the key's bounds; else the
// message in file units. Scaled values get a few ulps of slack, so that a Scenario written
// in code with M_PI / 2 passes a bound of 90 degrees.
std::string NumberProblem(const KeySpec& spec, const std::string& key, double internal,
                          double scale) {
  const double shown = FileUnits(internal, scale);
  if (!std::isfinite(internal))
    return fmt::format("{} = {} is not a finite number", key, NumberText(shown));
  const auto below = [&](const Bound& b) {
    const double bound = b.value * scale;
    const double slack = scale == 1.0 ? 0.0 : 1e-12 * std::abs(bound);
    return b.exclusive ? !(internal > bound) : !(internal >= bound - slack);
  };
  const auto above = [&](const Bound& b) {
    const double bound = b.value * scale;
    const double slack = scale == 1.0 ? 0.0 : 1e-12 * std::abs(bound);
    return b.exclusive ? !(internal < bound) : !(internal <= bound + slack);
  };
  if ((spec.min && below(*spec.min)) || (spec.max && above(*spec.max))) {
    return fmt::format("{} = {} is out of range: allowed {}{}", key, NumberText(shown),
                       RangeText(spec), UnitSuffix(spec));
  }
  return "";
}

std::string StringProblem(const KeySpec& spec, const std::string& key, const std::string& s) {
  if (spec.kind == Kind::kEnum) {
    if (std::find(spec.choices.begin(), spec.choices.end(), s) != spec.choices.end()) return "";
    std::string hint;
    if (std::string n = Nearest(s, spec.choices, 3); !n.empty())
      hint = " (did you mean " + QuotedText(n) + "?)";
    return fmt::format("{} = {} is not allowed: expected one of {}{}", key, QuotedText(s),
                       ChoicesText(spec), hint);
  }
  if (s.empty()) return key + " is empty: expected a non-empty string";
  for (const char c : s)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return key + " = " + QuotedText(s) + " contains a control character";
  return "";
}

std::string SizeProblem(const KeySpec& spec, const std::string& key, size_t n,
                        const std::string& text) {
  const bool ok = spec.size == kPair ? n == 2
                                     : n >= static_cast<size_t>(dynamics::kMinLinksPerArm) &&
                                           n <= static_cast<size_t>(dynamics::kMaxLinksPerArm);
  if (ok) return "";
  return fmt::format("{} = {} has {} entries: expected {}", key, text, n, ExpectedText(spec));
}

std::string KeyRef::Display() const {
  return index < 0 ? base : fmt::format("{}[{}]", base, index);
}

KeyRef ParseKeyRef(std::string_view text) {
  KeyRef ref;
  const size_t open = text.find('[');
  if (open == std::string_view::npos) {
    ref.base = std::string(text);
    return ref;
  }
  ref.base = std::string(text.substr(0, open));
  const std::string_view digits = text.substr(open + 1, text.size() - open - 2);
  int index = -1;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), index);
  ref.ok = text.back() == ']' && !digits.empty() && ec == std::errc() &&
           end == digits.data() + digits.size() && index >= 0;
  ref.index = index;
  return ref;
}

std::string Trim(std::string_view s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

bool IsPlainKey(std::string_view k) {
  return !k.empty() && std::all_of(k.begin(), k.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

std::vector<std::string> SplitKey(const std::string& key) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', start)) {
    parts.push_back(key.substr(start, dot - start));
    start = dot + 1;
  }
  parts.push_back(key.substr(start));
  return parts;
}

bool IsNumericSpec(const KeySpec& spec, const KeyRef& ref) {
  return ref.index < 0 ? spec.kind == Kind::kNumber || spec.kind == Kind::kInteger
                       : spec.kind == Kind::kNumberArray;
}

std::string KindName(const KeySpec& spec) {
  switch (spec.kind) {
    case Kind::kNumber:
      return "number";
    case Kind::kInteger:
      return "integer";
    case Kind::kBool:
      return "bool";
    case Kind::kString:
    case Kind::kEnum:
      return "string";
    case Kind::kNumberArray:
      return spec.size == kPair ? "number[2]" : "number[links]";
  }
  return "";
}

}  // namespace schema

std::string SchemaMarkdown() {
  using namespace schema;
  std::string out;
  std::string table;
  for (const KeySpec& spec : Schema()) {
    if (const std::string t = spec.key.substr(0, spec.key.rfind('.')); t != table) {
      out += fmt::format("{}### `[{}]`\n\n", out.empty() ? "" : "\n", t);
      out += "| Key | Type | Unit | Default | Allowed | Meaning |\n";
      out += "| --- | --- | --- | --- | --- | --- |\n";
      table = t;
    }
    std::string allowed;
    switch (spec.kind) {
      case Kind::kNumber:
      case Kind::kInteger:
        allowed = RangeText(spec);
        break;
      case Kind::kBool:
        allowed = "`true`, `false`";
        break;
      case Kind::kString:
        allowed = "non-empty";
        break;
      case Kind::kEnum:
        for (const std::string& c : spec.choices) {
          allowed += allowed.empty() ? "`" : ", `";
          allowed += QuotedText(c) + "`";
        }
        break;
      case Kind::kNumberArray:
        allowed = spec.size == kPair ? "2 entries"
                                     : fmt::format("{} to {} entries", dynamics::kMinLinksPerArm,
                                                   dynamics::kMaxLinksPerArm);
        if (spec.min || spec.max) allowed += ", each " + RangeText(spec);
        break;
    }
    // fmt, not "`" + std::string&&: GCC 12 reports a false -Wrestrict for the latter here.
    if (spec.tuning)
      allowed += fmt::format("; tuned in [{}, {}]", NumberText(spec.tuning->first),
                             NumberText(spec.tuning->second));
    const std::string fallback = spec.fallback ? fmt::format("`{}`", ValueText(*spec.fallback))
                                 : !spec.inherits.empty() ? fmt::format("`{}`", spec.inherits)
                                                          : std::string("**required**");
    out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", spec.key, KindName(spec),
                       spec.unit.empty() ? "-" : spec.unit, fallback, allowed, spec.description);
  }
  return out;
}

}  // namespace recap::planner
