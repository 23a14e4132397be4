#include "recap/studies/study.h"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "recap/common/format.h"
#include "recap/planner/input_file.h"

namespace recap::studies {
namespace {

constexpr double kPi = 3.14159265358979323846;
// A truncated normal is drawn by rejection; below this probability of landing inside the
// bounds the draws would crawl, and a uniform describes such a narrow window as well.
constexpr double kMinTruncatedMass = 1e-3;

const char* KindName(DistributionKind kind) {
  switch (kind) {
    case DistributionKind::kUniform:
      return "uniform";
    case DistributionKind::kNormal:
      return "normal";
    case DistributionKind::kTruncatedNormal:
      return "truncated-normal";
    case DistributionKind::kLogNormal:
      return "log-normal";
    case DistributionKind::kChoice:
      return "choice";
    case DistributionKind::kUniformInteger:
      return "uniform-integer";
  }
  return "";
}

constexpr const char* kAllowedDists =
    "\"uniform\" (min, max), \"normal\" (mean, sd), \"truncated-normal\" (mean, sd, min, max), "
    "\"log-normal\" (median or mu, and sigma), \"choice\" (values, optional weights), "
    "\"uniform-integer\" (min, max: integers, both included)";

double StandardNormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// Errors carry "file:line:column: " like those of scenario files (planner/input_file.h).
class Problems {
 public:
  explicit Problems(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const toml::node* where, const std::string& key,
                         const std::string& message) const {
    planner::FailAt(source_, where, key, message);
  }

 private:
  std::string source_;
};

std::string NodeText(const toml::node& node) {
  std::ostringstream out;
  node.visit([&out](auto&& v) { out << v; });
  return out.str();
}

std::optional<double> AsNumber(const toml::node* node) {
  if (!node) return std::nullopt;
  if (const auto* f = node->as_floating_point()) return f->get();
  if (const auto* i = node->as_integer()) return static_cast<double>(i->get());
  return std::nullopt;
}

// Reads one distribution table, checking every parameter (the key was checked already).
Distribution ParseDistribution(const std::string& key, const toml::table& table,
                               const Problems& problems) {
  Distribution d;
  d.key = key;
  const toml::node* dist_node = table.get("dist");
  const std::string where = fmt::format("[distributions] {}", key);
  if (!dist_node || !dist_node->is_string()) {
    problems.Fail(&table, key,
                  fmt::format("{}: needs dist = one of {}", where, kAllowedDists));
  }
  const std::string name = dist_node->as_string()->get();
  std::vector<std::string> params;
  if (name == "uniform") {
    d.kind = DistributionKind::kUniform;
    params = {"min", "max"};
  } else if (name == "normal") {
    d.kind = DistributionKind::kNormal;
    params = {"mean", "sd"};
  } else if (name == "truncated-normal") {
    d.kind = DistributionKind::kTruncatedNormal;
    params = {"mean", "sd", "min", "max"};
  } else if (name == "log-normal") {
    d.kind = DistributionKind::kLogNormal;
    params = {"sigma", table.contains("median") ? "median" : "mu"};
  } else if (name == "uniform-integer") {
    d.kind = DistributionKind::kUniformInteger;
    params = {"min", "max"};
  } else if (name == "choice") {
    d.kind = DistributionKind::kChoice;
    params = {"values"};
    if (table.contains("weights")) params.push_back("weights");
  } else {
    problems.Fail(dist_node, key,
                  fmt::format("{}: unknown dist = \"{}\": allowed are {}", where, name,
                              kAllowedDists));
  }
  // Unknown parameters are mistakes (a misspelt "sd" would otherwise leave it missing).
  for (auto&& [k, node] : table) {
    const std::string param(k.str());
    if (param != "dist" && std::find(params.begin(), params.end(), param) == params.end()) {
      std::string allowed;
      for (const std::string& p : params) allowed += (allowed.empty() ? "" : ", ") + p;
      problems.Fail(&node, key,
                    fmt::format("{}: '{}' is not a parameter of dist = \"{}\": it takes {}{}",
                                where, param, name, allowed,
                                d.kind == DistributionKind::kLogNormal
                                    ? " (median or mu, not both)"
                                    : ""));
    }
  }
  auto number = [&](const std::string& param) {
    const toml::node* node = table.get(param);
    if (!node) {
      problems.Fail(&table, key,
                    fmt::format("{}: dist = \"{}\" needs {}", where, name, param));
    }
    const std::optional<double> value = AsNumber(node);
    if (!value || !std::isfinite(*value)) {
      problems.Fail(node, key,
                    fmt::format("{}: {} = {} must be a finite number", where, param,
                                NodeText(*node)));
    }
    return *value;
  };
  auto numbers = [&](const std::string& param) {
    const toml::node* node = table.get(param);
    const toml::array* array = node ? node->as_array() : nullptr;
    if (!array || array->empty()) {
      problems.Fail(node ? node : &table, key,
                    fmt::format("{}: {} must be a non-empty array of numbers", where, param));
    }
    std::vector<double> out;
    for (const toml::node& element : *array) {
      const std::optional<double> value = AsNumber(&element);
      if (!value || !std::isfinite(*value)) {
        problems.Fail(&element, key,
                      fmt::format("{}: {} has {}, not a finite number", where, param,
                                  NodeText(element)));
      }
      out.push_back(*value);
    }
    return out;
  };
  auto fail_at = [&](const std::string& param, const std::string& message) {
    problems.Fail(table.get(param), key, fmt::format("{}: {}", where, message));
  };

  switch (d.kind) {
    case DistributionKind::kUniform:
      d.a = number("min");
      d.b = number("max");
      if (d.a > d.b) {
        fail_at("max", fmt::format("needs min <= max, got min = {} and max = {}",
                                   common::FormatNumber(d.a), common::FormatNumber(d.b)));
      }
      break;
    case DistributionKind::kUniformInteger:
      d.a = number("min");
      d.b = number("max");
      for (const auto& [param, v] : {std::pair<const char*, double>{"min", d.a}, {"max", d.b}}) {
        if (v != std::floor(v) || std::abs(v) > 0x1p53) {
          fail_at(param, fmt::format("{} = {} must be an integer (|value| <= 2^53)", param,
                                     common::FormatNumber(v)));
        }
      }
      if (d.a > d.b) {
        fail_at("max", fmt::format("needs min <= max, got min = {} and max = {}",
                                   common::FormatNumber(d.a), common::FormatNumber(d.b)));
      }
      break;
    case DistributionKind::kNormal:
    case DistributionKind::kTruncatedNormal:
      d.a = number("mean");
      d.b = number("sd");
      if (d.b < 0) fail_at("sd", fmt::format("sd = {} must be >= 0", common::FormatNumber(d.b)));
      if (d.kind == DistributionKind::kTruncatedNormal) {
        d.min = number("min");
        d.max = number("max");
        if (d.min > d.max) {
          fail_at("max", fmt::format("needs min <= max, got min = {} and max = {}",
                                     common::FormatNumber(d.min), common::FormatNumber(d.max)));
        }
        const bool inside = d.min <= d.a && d.a <= d.max;
        if (d.b == 0 && !inside) {
          fail_at("mean", fmt::format("with sd = 0 the mean {} must lie in [min, max] = [{}, {}]",
                                      common::FormatNumber(d.a), common::FormatNumber(d.min),
                                      common::FormatNumber(d.max)));
        }
        if (d.b > 0) {
          const double mass =
              StandardNormalCdf((d.max - d.a) / d.b) - StandardNormalCdf((d.min - d.a) / d.b);
          if (mass < kMinTruncatedMass) {
            fail_at("min", fmt::format("[min, max] = [{}, {}] holds only {:.2g} of the normal's "
                                       "probability (at least {} needed): use dist = \"uniform\"",
                                       common::FormatNumber(d.min), common::FormatNumber(d.max),
                                       mass, kMinTruncatedMass));
          }
        }
      }
      break;
    case DistributionKind::kLogNormal:
      d.b = number("sigma");
      if (d.b < 0) {
        fail_at("sigma", fmt::format("sigma = {} must be >= 0", common::FormatNumber(d.b)));
      }
      if (table.contains("median")) {
        const double median = number("median");
        if (median <= 0) {
          fail_at("median", fmt::format("median = {} must be > 0", common::FormatNumber(median)));
        }
        d.a = std::log(median);
      } else {
        d.a = number("mu");
      }
      break;
    case DistributionKind::kChoice:
      d.values = numbers("values");
      if (table.contains("weights")) {
        d.weights = numbers("weights");
        if (d.weights.size() != d.values.size()) {
          fail_at("weights", fmt::format("weights has {} entries but values has {}",
                                         d.weights.size(), d.values.size()));
        }
        for (double w : d.weights) {
          if (w < 0) fail_at("weights", "every weight must be >= 0");
        }
      } else {
        d.weights.assign(d.values.size(), 1.0);
      }
      const double total = std::accumulate(d.weights.begin(), d.weights.end(), 0.0);
      if (!(total > 0)) fail_at("weights", "the weights must not all be 0");
      for (double& w : d.weights) w /= total;
      break;
  }
  return d;
}

// The values of `d` that must be inside the key's allowed range.
std::vector<double> ExtremeValues(const Distribution& d) {
  switch (d.kind) {
    case DistributionKind::kUniform:
    case DistributionKind::kUniformInteger:
      return {d.a, d.b};
    case DistributionKind::kNormal:
      return {d.a};
    case DistributionKind::kTruncatedNormal:
      return {d.min, d.max};
    case DistributionKind::kLogNormal:
      return {std::exp(d.a)};
    case DistributionKind::kChoice:
      return d.values;
  }
  return {};
}

// Collects the distribution tables under `table`: quoted keys ("target.mass" = {...}) and
// dotted or nested ones (target.mass = {...}) both name the key "target.mass".
void CollectDistributions(const toml::table& table, const std::string& prefix,
                          std::vector<std::pair<std::string, const toml::table*>>& out,
                          const Problems& problems) {
  for (auto&& [k, node] : table) {
    const std::string key =
        prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    const toml::table* sub = node.as_table();
    if (!sub) {
      problems.Fail(&node, key,
                    fmt::format("[distributions] {} = {}: expected a table such as "
                                "{{ dist = \"normal\", mean = 50, sd = 5 }}",
                                key, NodeText(node)));
    }
    if (sub->contains("dist")) {
      out.emplace_back(key, sub);
    } else {
      CollectDistributions(*sub, key, out, problems);
    }
  }
}

}  // namespace

std::string Distribution::Describe() const {
  using common::FormatNumber;
  switch (kind) {
    case DistributionKind::kUniform:
      return fmt::format("dist = \"uniform\", min = {}, max = {}", FormatNumber(a),
                         FormatNumber(b));
    case DistributionKind::kNormal:
      return fmt::format("dist = \"normal\", mean = {}, sd = {}", FormatNumber(a), FormatNumber(b));
    case DistributionKind::kTruncatedNormal:
      return fmt::format("dist = \"truncated-normal\", mean = {}, sd = {}, min = {}, max = {}",
                         FormatNumber(a), FormatNumber(b), FormatNumber(min), FormatNumber(max));
    case DistributionKind::kLogNormal:
      return fmt::format("dist = \"log-normal\", mu = {}, sigma = {}", FormatNumber(a),
                         FormatNumber(b));
    case DistributionKind::kChoice: {
      std::string v, w;
      for (size_t i = 0; i < values.size(); ++i) {
        v += (i ? ", " : "") + FormatNumber(values[i]);
        w += (i ? ", " : "") + FormatNumber(weights[i]);
      }
      return fmt::format("dist = \"choice\", values = [{}], weights = [{}]", v, w);
    }
    case DistributionKind::kUniformInteger:
      return fmt::format("dist = \"uniform-integer\", min = {}, max = {}", FormatNumber(a),
                         FormatNumber(b));
  }
  return KindName(kind);
}

uint64_t SampleSeed(uint64_t study_seed, int64_t sample) {
  // splitmix64 (Steele, Lea and Flood 2014; the constants of Vigna's reference code).
  uint64_t z = study_seed ^ (static_cast<uint64_t>(sample) * 0x9E3779B97F4A7C15ULL);
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double SampleGenerator::Uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double SampleGenerator::Normal() {
  const double u1 = 1.0 - Uniform();  // (0, 1]: log(u1) is finite
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

double DrawValue(const Distribution& d, SampleGenerator& gen) {
  switch (d.kind) {
    case DistributionKind::kUniform:
      return d.a + (d.b - d.a) * gen.Uniform();
    case DistributionKind::kUniformInteger:
      // floor of a uniform on [a, b + 1): exact for spans below 2^53.
      return std::min(d.b, d.a + std::floor((d.b - d.a + 1.0) * gen.Uniform()));
    case DistributionKind::kNormal:
      return d.a + d.b * gen.Normal();
    case DistributionKind::kTruncatedNormal: {
      if (d.b == 0) return d.a;
      // Rejection: exact, and the load check bounds the expected number of tries by 1000.
      for (;;) {
        const double x = d.a + d.b * gen.Normal();
        if (d.min <= x && x <= d.max) return x;
      }
    }
    case DistributionKind::kLogNormal:
      return std::exp(d.a + d.b * gen.Normal());
    case DistributionKind::kChoice: {
      const double u = gen.Uniform();
      double cumulative = 0.0;
      for (size_t i = 0; i < d.values.size(); ++i) {
        cumulative += d.weights[i];
        if (u < cumulative) return d.values[i];
      }
      // Rounding can leave the cumulative sum just below 1: the last non-zero weight.
      for (size_t i = d.values.size(); i-- > 0;) {
        if (d.weights[i] > 0) return d.values[i];
      }
      return d.values.back();
    }
  }
  return NAN;
}

Study Study::FromFile(const std::string& path) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  return FromString(planner::ReadInputFile(path, "study"), path, dir.string());
}

Study Study::FromString(const std::string& text, const std::string& source_name,
                        const std::string& base_dir) {
  Study study;
  study.source_name_ = source_name;
  study.text_ = text;
  const Problems problems(source_name);
  const toml::table root = planner::ParseToml(text, source_name);
  for (auto&& [k, node] : root) {
    if (k.str() != "study" && k.str() != "distributions") {
      problems.Fail(&node, std::string(k.str()),
                    fmt::format("unknown table [{}]: a study file has [study] and [distributions]",
                                k.str()));
    }
  }
  const toml::table* head = root["study"].as_table();
  if (!head) {
    problems.Fail(nullptr, "study",
                  "missing [study] table with scenario = \"...\", samples = N, seed = S");
  }
  for (auto&& [k, node] : *head) {
    const std::string key(k.str());
    if (key != "scenario" && key != "samples" && key != "seed" && key != "set") {
      problems.Fail(&node, "study." + key,
                    fmt::format("unknown key study.{}: allowed are scenario, samples, seed, set",
                                key));
    }
  }
  // scenario
  const toml::node* scenario_node = head->get("scenario");
  if (!scenario_node || !scenario_node->is_string()) {
    problems.Fail(scenario_node ? scenario_node : head, "study.scenario",
                  "study.scenario must name the base scenario file (relative to the study file)");
  }
  const std::string scenario_text = scenario_node->as_string()->get();
  std::filesystem::path scenario_path(scenario_text);
  if (scenario_path.is_relative() && !base_dir.empty()) {
    scenario_path = std::filesystem::path(base_dir) / scenario_path;
  }
  study.scenario_path_ = scenario_path.lexically_normal().string();
  // samples, seed
  auto integer = [&](const char* name, int64_t lowest, int64_t highest) -> int64_t {
    const toml::node* node = head->get(name);
    const std::string key = std::string("study.") + name;
    if (!node) problems.Fail(head, key, fmt::format("missing {} (an integer)", key));
    const auto* value = node->as_integer();
    if (!value || value->get() < lowest || value->get() > highest) {
      problems.Fail(node, key,
                    fmt::format("{} = {} must be an integer from {} to {}", key, NodeText(*node),
                                lowest, highest));
    }
    return value->get();
  };
  study.samples_ = integer("samples", 1, 1'000'000'000);
  study.seed_ = static_cast<uint64_t>(integer("seed", 0, INT64_MAX));
  // base scenario and overrides
  study.base_ = planner::ScenarioDocument::FromFile(study.scenario_path_);
  if (const toml::node* set = head->get("set")) {
    const toml::array* array = set->as_array();
    if (!array) {
      problems.Fail(set, "study.set",
                    "study.set must be an array of \"key=value\" strings, as for --set");
    }
    for (const toml::node& element : *array) {
      if (!element.is_string()) {
        problems.Fail(&element, "study.set",
                      fmt::format("study.set has {}, not a \"key=value\" string",
                                  NodeText(element)));
      }
      const std::string assignment = element.as_string()->get();
      try {
        study.base_.Set(assignment);
      } catch (const common::ParseError& e) {
        problems.Fail(&element, e.key(), fmt::format("study.set \"{}\": {}", assignment, e.what()));
      }
      study.overrides_.push_back(assignment);
    }
  }
  study.base_.Build();  // the base must be a valid scenario on its own
  // distributions
  std::vector<std::pair<std::string, const toml::table*>> tables;
  if (const toml::node* node = root.get("distributions")) {
    if (!node->is_table()) problems.Fail(node, "distributions", "distributions must be a table");
    CollectDistributions(*node->as_table(), "", tables, problems);
  }
  if (tables.empty()) {
    problems.Fail(nullptr, "distributions",
                  "no [distributions]: give at least one, e.g. "
                  "\"target.mass\" = { dist = \"normal\", mean = 50, sd = 5 }");
  }
  std::set<std::string> seen;
  for (const auto& [key, table] : tables) {
    if (!study.base_.IsNumericKey(key)) {
      std::string why;
      try {
        study.base_.GetNumber(key);
      } catch (const common::ParseError& e) {
        why = e.what();
      }
      problems.Fail(table, key,
                    fmt::format("[distributions] {}: not a numeric scenario key (a number key "
                                "of docs/scenarios.md, or key[i] for an array element){}",
                                key, why.empty() ? "" : ": " + why));
    }
    if (!seen.insert(key).second) {
      problems.Fail(table, key, fmt::format("[distributions] {} is given twice", key));
    }
    Distribution d = ParseDistribution(key, *table, problems);
    if (study.base_.IsIntegerKey(key)) {
      const bool integral =
          d.kind == DistributionKind::kUniformInteger ||
          (d.kind == DistributionKind::kChoice &&
           std::all_of(d.values.begin(), d.values.end(),
                       [](double v) { return v == std::floor(v); }));
      if (!integral) {
        problems.Fail(table, key,
                      fmt::format("[distributions] {} is an integer key: use dist = "
                                  "\"uniform-integer\" (min, max) or \"choice\" with integer "
                                  "values, not dist = \"{}\"",
                                  key, KindName(d.kind)));
      }
    }
    for (double value : ExtremeValues(d)) {
      planner::ScenarioDocument copy = study.base_;
      try {
        copy.SetNumber(key, value);
      } catch (const common::ParseError& e) {
        problems.Fail(table, key,
                      fmt::format("[distributions] {}: {} is not an allowed value: {}", key,
                                  common::FormatNumber(value), e.what()));
      }
    }
    study.distributions_.push_back(std::move(d));
  }
  std::sort(study.distributions_.begin(), study.distributions_.end(),
            [](const Distribution& x, const Distribution& y) { return x.key < y.key; });
  return study;
}

std::vector<std::string> Study::keys() const {
  std::vector<std::string> out;
  for (const Distribution& d : distributions_) out.push_back(d.key);
  return out;
}

std::vector<double> Study::Draw(int64_t sample) const {
  SampleGenerator gen(SampleSeed(seed_, sample));
  std::vector<double> values;
  values.reserve(distributions_.size());
  for (const Distribution& d : distributions_) values.push_back(DrawValue(d, gen));
  return values;
}

planner::ScenarioDocument Study::Resolve(int64_t sample) const { return Resolve(Draw(sample)); }

planner::ScenarioDocument Study::Resolve(const std::vector<double>& values) const {
  return ApplyTo(base_, values);
}

planner::ScenarioDocument Study::ApplyTo(planner::ScenarioDocument doc,
                                         const std::vector<double>& values) const {
  for (size_t i = 0; i < distributions_.size(); ++i)
    doc.SetNumber(distributions_[i].key, values[i]);
  return doc;
}

Study Study::FromDistributions(planner::ScenarioDocument base,
                               std::vector<Distribution> distributions, int64_t samples,
                               uint64_t seed, const std::string& source_name) {
  Study study;
  study.source_name_ = source_name;
  study.scenario_path_ = base.source_name();
  study.samples_ = samples;
  study.seed_ = seed;
  auto fail = [&](const std::string& key, const std::string& message) {
    throw common::ParseError({source_name, 0, 0, message, key},
                             fmt::format("{}: {}", source_name, message));
  };
  if (samples < 1) fail("samples", fmt::format("samples = {}: need >= 1", samples));
  base.Build();
  std::set<std::string> seen;
  for (const Distribution& d : distributions) {
    if (!base.IsNumericKey(d.key)) fail(d.key, d.key + ": not a numeric scenario key");
    if (!seen.insert(d.key).second) fail(d.key, d.key + " is given twice");
    if (d.kind == DistributionKind::kTruncatedNormal && !(d.b > 0 && d.min < d.max))
      fail(d.key, fmt::format("{}: {}: need sd > 0 and min < max", d.key, d.Describe()));
    for (double value : ExtremeValues(d)) {
      planner::ScenarioDocument copy = base;
      try {
        copy.SetNumber(d.key, value);
      } catch (const common::ParseError& e) {
        fail(d.key, fmt::format("{}: {} is not an allowed value: {}", d.key,
                                common::FormatNumber(value), e.what()));
      }
    }
  }
  std::sort(distributions.begin(), distributions.end(),
            [](const Distribution& x, const Distribution& y) { return x.key < y.key; });
  study.distributions_ = std::move(distributions);
  study.base_ = std::move(base);
  for (const Distribution& d : study.distributions_)
    study.text_ += fmt::format("\"{}\" = {{ {} }}\n", d.key, d.Describe());
  return study;
}

std::vector<std::string> Study::Fingerprint() const {
  std::vector<std::string> lines;
  lines.push_back(fmt::format("study.samples = {}", samples_));
  lines.push_back(fmt::format("study.seed = {}", seed_));
  std::string set;
  for (const std::string& s : overrides_) set += (set.empty() ? "" : ", ") + ("\"" + s + "\"");
  lines.push_back(fmt::format("study.set = [{}]", set));
  lines.push_back(fmt::format("base scenario {} (resolved, hash {})",
                              std::filesystem::path(scenario_path_).filename().string(),
                              base_.Hash()));
  for (const Distribution& d : distributions_) {
    lines.push_back(fmt::format("[distributions] {} = {{ {} }}", d.key, d.Describe()));
  }
  return lines;
}

}  // namespace recap::studies
