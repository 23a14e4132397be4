#include "recap/estimation/observations.h"

#include <fmt/core.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "recap/common/csv.h"
#include "recap/common/diagnostics.h"
#include "recap/common/units.h"

namespace recap::estimation {
namespace {

// An error at a line of the log: common::ParseError (an std::invalid_argument), "file:line: ...".
[[noreturn]] void FailAt(const std::string& source, int line, std::string message) {
  throw common::ParseError({source, line, 0, std::move(message)});
}

// Positions beyond 100 m are millimetres: the robot and target fit in a few metres.
void CheckPosition(double v, const std::string& column, const std::string& source, int line) {
  constexpr double kMaxPosition = 100.0;  // [m]
  if (std::abs(v) > kMaxPosition) {
    FailAt(source, line,
           fmt::format("column {} = {} is beyond {} m: the positions look like millimetres; "
                       "columns ending in _m are metres",
                       column, v, kMaxPosition));
  }
}

bool IsDropout(const std::string& cell) {
  std::string lower;
  for (char ch : cell) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return lower.empty() || lower == "nan" || lower == "-nan" || lower == "na" || lower == "null";
}

// An angle column: its name in the file and whether its values are degrees.
struct AngleColumn {
  int index = -1;
  std::string name;
  bool degrees = false;
};

const char* kDeclareAdvice =
    "declare them: name the columns *_deg (target_attitude_deg, link_k_angle_deg), put "
    "\"units\": {\"angle\": \"deg\"} in the sidecar, or pass --angle-unit deg";

// Undeclared radian columns whose values can only be degrees: a link angle that spans more
// than a turn and a radian (a link never turns a full revolution during a capture) or lies
// beyond two turns, or a target attitude that jumps by more than 2 pi + 1 between two rows
// (a radian value wrapping jumps by 2 pi; a degree value wrapping, by 360).
void DetectDegrees(const std::vector<double>& v, const std::vector<int>& lines,
                   const std::string& column, bool is_attitude, const std::string& source) {
  if (v.empty()) return;
  auto fail = [&](size_t i, const std::string& why) {
    FailAt(source, lines[i],
           fmt::format("column {} = {} {}: the angles look like degrees; {}", column, v[i], why,
                       kDeclareAdvice));
  };
  if (is_attitude) {
    for (size_t i = 1; i < v.size(); ++i) {
      if (std::abs(v[i] - v[i - 1]) > 2.0 * M_PI + 1.0) {
        fail(i, fmt::format("jumps from {} on line {}", v[i - 1], lines[i - 1]));
      }
    }
    return;
  }
  size_t lo = 0, hi = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    if (std::abs(v[i]) > 4.0 * M_PI) fail(i, "is beyond two turns (4 pi)");
    if (v[i] < v[lo]) lo = i;
    if (v[i] > v[hi]) hi = i;
  }
  if (v[hi] - v[lo] > 2.0 * M_PI + 1.0) {
    fail(std::max(lo, hi), fmt::format("and {} on line {} span more than a turn",
                                       v[std::min(lo, hi)], lines[std::min(lo, hi)]));
  }
}

// Unwraps an angle series in time: each value is taken modulo 2 pi nearest the previous
// one carried on at the rate of the last 0.2 s or more, so that a dropout of a spinning
// target does not lose or gain a turn. An already unwrapped series is left as it is.
void Unwrap(std::vector<double>& a, const std::vector<double>& t) {
  size_t base = 0;
  for (size_t i = 1; i < a.size(); ++i) {
    while (base + 1 < i && t[i - 1] - t[base + 1] >= 0.2) ++base;
    const double rate =
        base + 1 < i && t[i - 1] - t[base] >= 0.2 ? (a[i - 1] - a[base]) / (t[i - 1] - t[base])
                                                  : 0.0;
    const double predicted = a[i - 1] + rate * (t[i] - t[i - 1]);
    a[i] = predicted + std::remainder(a[i] - predicted, 2.0 * M_PI);
  }
}

}  // namespace

AngleUnit ParseAngleUnit(const std::string& name) {
  if (name == "rad" || name == "radians") return AngleUnit::kRadians;
  if (name == "deg" || name == "degrees") return AngleUnit::kDegrees;
  throw std::invalid_argument(
      fmt::format("unknown angle unit '{}' (allowed: rad, deg)", name));
}

ObservationLog ParseObservationCsv(const std::string& text, const std::string& source,
                                   AngleUnit unit) {
  // RFC 4180 (quoted fields allowed), '#' comment lines and spaces around cells allowed:
  // logs come from motion-capture exports and hand edits. Bad quoting: file:line:col.
  common::CsvReadOptions csv;
  csv.comments = true;
  csv.trim = true;
  const std::vector<common::CsvRecord> records = common::ReadCsv(text, source, csv);
  std::map<std::string, int> column;
  std::vector<std::string> header;
  if (!records.empty()) {
    header = records.front().fields;
    for (int i = 0; i < static_cast<int>(header.size()); ++i) column[header[i]] = i;
  }
  auto require = [&](const std::string& name) {
    auto it = column.find(name);
    if (it == column.end()) {
      throw std::invalid_argument(fmt::format("{}: missing column {}", source, name));
    }
    return it->second;
  };
  auto optional = [&](const std::string& name) {
    auto it = column.find(name);
    return it == column.end() ? -1 : it->second;
  };
  // An angle column `stem_rad` or `stem_deg` (stem_rad_s / stem_deg_s for a rate).
  auto angle = [&](const std::string& stem, const std::string& tail, bool required) {
    AngleColumn a;
    const std::string rad = stem + "_rad" + tail, deg = stem + "_deg" + tail;
    const int r = optional(rad), d = optional(deg);
    if (r >= 0 && d >= 0) {
      throw std::invalid_argument(
          fmt::format("{}: both columns {} and {}: give the angle once", source, rad, deg));
    }
    if (d >= 0 && unit == AngleUnit::kRadians) {
      throw std::invalid_argument(fmt::format(
          "{}: column {} is in degrees but the angle unit is declared radians", source, deg));
    }
    if (r < 0 && d < 0) {
      if (required) throw std::invalid_argument(fmt::format("{}: missing column {}", source, rad));
      return a;
    }
    a.index = r >= 0 ? r : d;
    a.name = r >= 0 ? rad : deg;
    a.degrees = d >= 0 || unit == AngleUnit::kDegrees;
    return a;
  };
  const int c_t = require("t_s"), c_x = require("target_x_m"), c_y = require("target_y_m");
  const AngleColumn c_a = angle("target_attitude", "", true);
  std::array<std::array<int, 2>, kArms> c_tip, c_vel;
  std::array<AngleColumn, kArms> c_link, c_rate;
  for (int k = 0; k < kArms; ++k) {
    const std::string p = fmt::format("tip_{}_", k + 1), l = fmt::format("link_{}_", k + 1);
    c_tip[k] = {require(p + "x_m"), require(p + "y_m")};
    c_link[k] = angle(l + "angle", "", true);
    c_vel[k] = {optional(p + "vx_m_s"), optional(p + "vy_m_s")};
    c_rate[k] = angle(l + "rate", "_s", false);
    const int present = (c_vel[k][0] >= 0) + (c_vel[k][1] >= 0) + (c_rate[k].index >= 0);
    if (present != 0 && present != 3) {
      throw std::invalid_argument(fmt::format(
          "{}: arm {} has only some of the velocity columns {}vx_m_s, {}vy_m_s, {}rate_rad_s",
          source, k + 1, p, p, l));
    }
  }
  const int columns = static_cast<int>(header.size());
  auto name_of = [&](int c) { return header[c]; };
  ObservationLog log;
  std::vector<int> lines;  // file line of each kept sample
  for (size_t r = 1; r < records.size(); ++r) {
    const int line_number = records[r].line;
    const std::vector<std::string>& cells = records[r].fields;
    if (static_cast<int>(cells.size()) != columns) {
      FailAt(source, line_number,
             fmt::format("{} cells, but the header has {} columns{}", cells.size(), columns,
                         static_cast<int>(cells.size()) < columns
                             ? fmt::format(" (column {} and after are missing)",
                                           name_of(static_cast<int>(cells.size())))
                             : std::string()));
    }
    bool dropout = false;
    // A cell's number; an empty or NaN cell is a dropout (the row is skipped).
    auto number = [&](int c) {
      if (IsDropout(cells[c])) {
        if (c == c_t) {
          FailAt(source, line_number, fmt::format("column {}: the time is missing", name_of(c)));
        }
        dropout = true;
        return 0.0;
      }
      size_t used = 0;
      double v = NAN;
      try {
        v = std::stod(cells[c], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != cells[c].size() || !std::isfinite(v)) {
        FailAt(source, line_number,
               fmt::format("column {}: '{}' is not a finite number", name_of(c), cells[c]));
      }
      return v;
    };
    ObservationSample s;
    s.t = number(c_t);
    s.target = {number(c_x), number(c_y), number(c_a.index)};
    for (int k = 0; k < kArms; ++k) {
      s.arms[k].tip = {number(c_tip[k][0]), number(c_tip[k][1])};
      s.arms[k].angle = number(c_link[k].index);
      if (c_vel[k][0] >= 0) {
        s.arms[k].has_velocity = true;
        s.arms[k].tip_velocity = {number(c_vel[k][0]), number(c_vel[k][1])};
        s.arms[k].rate = number(c_rate[k].index);
      }
    }
    if (!log.samples.empty() && !(s.t > log.samples.back().t)) {
      FailAt(source, line_number,
             fmt::format("column {}: time {} does not increase", name_of(c_t), s.t));
    }
    if (dropout) {
      log.skipped_lines.push_back(line_number);
      continue;
    }
    CheckPosition(s.target.x(), name_of(c_x), source, line_number);
    CheckPosition(s.target.y(), name_of(c_y), source, line_number);
    for (int k = 0; k < kArms; ++k) {
      CheckPosition(s.arms[k].tip.x(), name_of(c_tip[k][0]), source, line_number);
      CheckPosition(s.arms[k].tip.y(), name_of(c_tip[k][1]), source, line_number);
    }
    log.samples.push_back(s);
    lines.push_back(line_number);
  }
  // Angle columns: degrees converted, undeclared degrees refused, then unwrapped in time.
  const size_t n = log.samples.size();
  std::vector<double> t(n), v(n);
  for (size_t i = 0; i < n; ++i) t[i] = log.samples[i].t;
  auto process = [&](const AngleColumn& c, bool is_attitude, bool is_rate, auto&& get) {
    for (size_t i = 0; i < n; ++i) v[i] = get(log.samples[i]);
    if (c.degrees) {
      for (double& x : v) x *= common::kDegToRad;
      log.angles_in_degrees = true;
    } else if (unit == AngleUnit::kUndeclared && !is_rate) {
      DetectDegrees(v, lines, c.name, is_attitude, source);
    }
    if (!is_rate) Unwrap(v, t);
    for (size_t i = 0; i < n; ++i) get(log.samples[i]) = v[i];
  };
  process(c_a, true, false, [](ObservationSample& s) -> double& { return s.target.z(); });
  for (int k = 0; k < kArms; ++k) {
    process(c_link[k], false, false,
            [k](ObservationSample& s) -> double& { return s.arms[k].angle; });
    if (c_rate[k].index >= 0) {
      process(c_rate[k], false, true,
              [k](ObservationSample& s) -> double& { return s.arms[k].rate; });
    }
  }
  return log;
}

void ApplySidecar(const nlohmann::json& j, ObservationMeta* meta, const std::string& source) {
  try {
    if (j.contains("geometry")) {
      const auto& g = j.at("geometry");
      if (g.contains("target_radius_m")) meta->target_radius = g.at("target_radius_m");
      if (g.contains("tip_radius_m")) {
        const auto& r = g.at("tip_radius_m");
        for (int k = 0; k < kArms; ++k) meta->tip_radius[k] = r.is_array() ? r.at(k) : r;
      }
    }
    if (j.contains("contact_law") && j.at("contact_law") != "spring-damper") {
      throw std::invalid_argument(fmt::format(
          "{}: contact law {} is not supported: the estimator fits the spring-damper law",
          source, j.at("contact_law").get<std::string>()));
    }
    if (j.contains("rate_hz")) meta->rate_hz = j.at("rate_hz");
    if (j.contains("scenario")) meta->scenario = j.at("scenario");
    if (j.contains("noise")) {
      const auto& n = j.at("noise");
      if (n.contains("position_m")) meta->noise_position = n.at("position_m");
      if (n.contains("angle_rad")) meta->noise_angle = n.at("angle_rad");
      if (n.contains("seed")) meta->seed = n.at("seed");
    }
    // "known_values": what is known apart from the log; older sidecars call it "truth".
    const char* known = j.contains("known_values") ? "known_values" : "truth";
    if (j.contains(known)) {
      const auto& t = j.at(known);
      PhysicalParams p;
      p.mass = t.value("mass_kg", NAN);
      p.inertia = t.value("inertia_kg_m2", NAN);
      p.friction = t.value("friction", NAN);
      p.stiffness = t.value("stiffness_n_per_m", NAN);
      p.damping = t.value("damping_n_s_per_m", NAN);
      p.regularization = t.value("regularization_m_per_s", NAN);
      meta->truth = p;
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(fmt::format("{}: {}", source, e.what()));
  }
}

AngleUnit SidecarAngleUnit(const nlohmann::json& j, const std::string& source) {
  if (!j.contains("units") || !j.at("units").contains("angle")) return AngleUnit::kUndeclared;
  const auto& a = j.at("units").at("angle");
  if (!a.is_string()) {
    throw std::invalid_argument(fmt::format("{}: units.angle must be \"rad\" or \"deg\"", source));
  }
  try {
    return ParseAngleUnit(a.get<std::string>());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: units.angle: {}", source, e.what()));
  }
}

ObservationLog ReadObservationLog(const std::string& csv_path, AngleUnit unit) {
  std::ifstream in(csv_path, std::ios::binary);
  if (!in) throw std::invalid_argument(fmt::format("cannot read observation log {}", csv_path));
  std::stringstream text;
  text << in.rdbuf();
  const std::filesystem::path sidecar = std::filesystem::path(csv_path).replace_extension(".json");
  nlohmann::json j;
  const bool has_sidecar = std::filesystem::exists(sidecar);
  if (has_sidecar) {
    std::ifstream js(sidecar);
    try {
      j = nlohmann::json::parse(js);
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(fmt::format("{}: {}", sidecar.string(), e.what()));
    }
    if (unit == AngleUnit::kUndeclared) unit = SidecarAngleUnit(j, sidecar.string());
  }
  ObservationLog log = ParseObservationCsv(text.str(), csv_path, unit);
  if (has_sidecar) ApplySidecar(j, &log.meta, sidecar.string());
  return log;
}

}  // namespace recap::estimation
