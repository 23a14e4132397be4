// The parsed contents of a scenario document and the Resolver that checks them against the
// schema. Internal to planner (scenario_io.cc, resolver.cc).
#pragma once

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "recap/planner/scenario_io.h"
#include "schema.h"

namespace recap::planner {

namespace internal {

struct DocumentData {
  struct Position {
    int key_line = 0, key_column = 0;
    int value_line = 0, value_column = 0;
  };
  toml::table root;
  std::string source;
  // Keyed by "a.b.c" and "a.b.c[i]". Kept apart from the table because toml++ drops source
  // positions when a node is copied, and documents are copied.
  std::map<std::string, Position> positions;
  // Values set by Set/SetNumber: key (or "key[i]") -> where it came from.
  struct Override {
    std::string source;  // "--set" or "SetNumber"
    std::string text;    // "--set target.mass=50"
  };
  std::map<std::string, Override> overrides;

  void RecordPositions(const toml::table& table, const std::string& prefix) {
    for (auto&& [k, node] : table) {
      const std::string name = prefix + std::string(k.str());
      positions[name] = {
          static_cast<int>(k.source().begin.line), static_cast<int>(k.source().begin.column),
          static_cast<int>(node.source().begin.line), static_cast<int>(node.source().begin.column)};
      if (const toml::table* t = node.as_table()) RecordPositions(*t, name + ".");
      if (const toml::array* a = node.as_array()) {
        for (size_t i = 0; i < a->size(); ++i) {
          const toml::source_region& r = a->get(i)->source();
          positions[fmt::format("{}[{}]", name, i)] = {
              static_cast<int>(r.begin.line), static_cast<int>(r.begin.column),
              static_cast<int>(r.begin.line), static_cast<int>(r.begin.column)};
        }
      }
    }
  }

  const toml::node* Find(const std::string& key) const {
    const toml::table* table = &root;
    const std::vector<std::string> parts = schema::SplitKey(key);
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      const toml::node* n = table->get(parts[i]);
      if (!n || !n->is_table()) return nullptr;
      table = n->as_table();
    }
    return table->get(parts.back());
  }

  // The table that holds `key`, created as needed.
  toml::table& Parent(const std::string& key, const std::string& source) {
    toml::table* table = &root;
    const std::vector<std::string> parts = schema::SplitKey(key);
    std::string prefix;
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      if (i) prefix += ".";
      prefix += parts[i];
      toml::node* n = table->get(parts[i]);
      if (!n) n = &table->insert_or_assign(parts[i], toml::table{}).first->second;
      if (!n->is_table()) {
        throw InputErrorAt(fmt::format("{}: {} is not a table in {}, so {} cannot be set", source,
                                       prefix, this->source, key),
                           source, 0, 0, key);
      }
      table = n->as_table();
    }
    return *table;
  }
};

}  // namespace internal

namespace schema {

using Impl = internal::DocumentData;

struct Problem {
  std::string key;
  std::string message;
  std::string source;
  int line = 0;
  int column = 0;
  std::string via;  // the override that set the value, if any

  std::string Text() const {
    if (!via.empty()) return via + ": " + message;
    if (line > 0) return fmt::format("{}:{}:{}: {}", source, line, column, message);
    return source + ": " + message;
  }
  // File positions first (in file order), then overrides, then missing keys.
  int Rank() const { return !via.empty() ? 1 : line > 0 ? 0 : 2; }
};

// Checks a document against the schema, collecting every problem (resolver.cc).
class Resolver {
 public:
  explicit Resolver(const Impl& doc) : doc_(doc) {}

  // Where the value of `key` (maybe "key[i]") came from.
  Problem At(const std::string& key, const std::string& message, bool key_position = false) const;
  void Add(Problem p);
  // Unknown keys and sections that are not tables.
  void CheckStructure();
  // The value of `spec` in file units: the document's, else the default. nullopt when the
  // value is missing (a problem if `report_missing`) or has a problem.
  std::optional<Value> Resolve(const KeySpec& spec, bool report_missing);
  // Every links array of an arm has one entry per link of that arm.
  void CheckLinkArrays(const std::vector<std::optional<Value>>& values);
  // A shared links key that both arms override is refused when nothing would use it.
  void CheckUnusedSharedLinks();
  // Throws the problems as one InputError: the first (in file order) gives source, line,
  // column and key; the message lists them all.
  void ThrowIfAny();

 private:
  void Walk(const toml::table& table, const std::string& prefix);
  std::optional<Value> TypeProblem(const KeySpec& spec, const std::string& key,
                                   const toml::node& node, bool element = false);
  bool Accept(const std::string& key, const std::string& message);
  std::optional<double> ParseDouble(const KeySpec& spec, const std::string& key,
                                    const toml::node& node, bool element = false);
  std::optional<Value> Parse(const KeySpec& spec, const std::string& key, const toml::node& node);

  const Impl& doc_;
  std::vector<Problem> problems_;
};

// Every key of the document in schema order, in file units; throws InputError on problems.
std::vector<Value> ResolveAll(const Impl& doc);
void InsertValue(toml::table& table, const std::string& leaf, const Value& value);
nlohmann::json JsonValue(const Value& value);

}  // namespace schema
}  // namespace recap::planner
