#include "recap/estimation/observations.h"

#include <fmt/core.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace recap::estimation {
namespace {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    cells.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// Wrong units, guessed from magnitudes where that is cheap and safe: the robot and target
// fit in a few metres, so a position beyond 100 m is millimetres; a link never turns a full
// revolution, so a link angle beyond 2 pi is degrees; a target attitude that jumps by more
// than 2 pi + 1 between samples cannot be a radian value wrapping, so it is degrees.
void CheckUnits(const ObservationSample& s, const ObservationSample* previous,
                const std::string& source, int line) {
  constexpr double kMaxPosition = 100.0;  // [m]
  auto position = [&](double v, const std::string& column) {
    if (std::abs(v) > kMaxPosition) {
      throw std::invalid_argument(fmt::format(
          "{}:{}: {} = {} is beyond {} m: the positions look like millimetres; columns ending "
          "in _m are metres",
          source, line, column, v, kMaxPosition));
    }
  };
  position(s.target.x(), "target_x_m");
  position(s.target.y(), "target_y_m");
  for (int k = 0; k < kArms; ++k) {
    position(s.arms[k].tip.x(), fmt::format("tip_{}_x_m", k + 1));
    position(s.arms[k].tip.y(), fmt::format("tip_{}_y_m", k + 1));
    if (std::abs(s.arms[k].angle) > 2.0 * M_PI) {
      throw std::invalid_argument(fmt::format(
          "{}:{}: link_{}_angle_rad = {} is beyond 2 pi: the angles look like degrees; columns "
          "ending in _rad are radians",
          source, line, k + 1, s.arms[k].angle));
    }
  }
  if (previous && std::abs(s.target.z() - previous->target.z()) > 2.0 * M_PI + 1.0) {
    throw std::invalid_argument(fmt::format(
        "{}:{}: target_attitude_rad jumps from {} to {}: the angles look like degrees; columns "
        "ending in _rad are radians",
        source, line, previous->target.z(), s.target.z()));
  }
}

}  // namespace

ObservationLog ParseObservationCsv(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  std::map<std::string, int> column;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    const auto names = SplitCsvLine(line);
    for (int i = 0; i < static_cast<int>(names.size()); ++i) column[names[i]] = i;
    break;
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
  const int c_t = require("t_s"), c_x = require("target_x_m"), c_y = require("target_y_m"),
            c_a = require("target_attitude_rad");
  std::array<std::array<int, 3>, kArms> c_arm, c_vel;
  for (int k = 0; k < kArms; ++k) {
    const std::string p = fmt::format("tip_{}_", k + 1), l = fmt::format("link_{}_", k + 1);
    c_arm[k] = {require(p + "x_m"), require(p + "y_m"), require(l + "angle_rad")};
    c_vel[k] = {optional(p + "vx_m_s"), optional(p + "vy_m_s"), optional(l + "rate_rad_s")};
    const int present = (c_vel[k][0] >= 0) + (c_vel[k][1] >= 0) + (c_vel[k][2] >= 0);
    if (present != 0 && present != 3) {
      throw std::invalid_argument(fmt::format(
          "{}: arm {} has only some of the velocity columns {}vx_m_s, {}vy_m_s, {}rate_rad_s",
          source, k + 1, p, p, l));
    }
  }
  ObservationLog log;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line == "\r" || line[0] == '#') continue;
    const auto cells = SplitCsvLine(line);
    auto number = [&](int c) {
      if (c >= static_cast<int>(cells.size()) || cells[c].empty()) {
        throw std::invalid_argument(
            fmt::format("{}:{}: missing value in column {}", source, line_number, c + 1));
      }
      size_t used = 0;
      double v = NAN;
      try {
        v = std::stod(cells[c], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != cells[c].size() || !std::isfinite(v)) {
        throw std::invalid_argument(fmt::format("{}:{}: column {}: '{}' is not a finite number",
                                                source, line_number, c + 1, cells[c]));
      }
      return v;
    };
    ObservationSample s;
    s.t = number(c_t);
    s.target = {number(c_x), number(c_y), number(c_a)};
    for (int k = 0; k < kArms; ++k) {
      s.arms[k].tip = {number(c_arm[k][0]), number(c_arm[k][1])};
      s.arms[k].angle = number(c_arm[k][2]);
      if (c_vel[k][0] >= 0) {
        s.arms[k].has_velocity = true;
        s.arms[k].tip_velocity = {number(c_vel[k][0]), number(c_vel[k][1])};
        s.arms[k].rate = number(c_vel[k][2]);
      }
    }
    if (!log.samples.empty() && !(s.t > log.samples.back().t)) {
      throw std::invalid_argument(
          fmt::format("{}:{}: time {} does not increase", source, line_number, s.t));
    }
    CheckUnits(s, log.samples.empty() ? nullptr : &log.samples.back(), source, line_number);
    log.samples.push_back(s);
  }
  for (size_t i = 1; i < log.samples.size(); ++i) {
    auto unwrap = [](double& a, double prev) { a = prev + std::remainder(a - prev, 2.0 * M_PI); };
    unwrap(log.samples[i].target.z(), log.samples[i - 1].target.z());
    for (int k = 0; k < kArms; ++k) {
      unwrap(log.samples[i].arms[k].angle, log.samples[i - 1].arms[k].angle);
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
    if (j.contains("truth")) {
      const auto& t = j.at("truth");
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

ObservationLog ReadObservationLog(const std::string& csv_path) {
  std::ifstream in(csv_path, std::ios::binary);
  if (!in) throw std::invalid_argument(fmt::format("cannot read observation log {}", csv_path));
  std::stringstream text;
  text << in.rdbuf();
  ObservationLog log = ParseObservationCsv(text.str(), csv_path);
  const std::filesystem::path sidecar = std::filesystem::path(csv_path).replace_extension(".json");
  if (std::filesystem::exists(sidecar)) {
    std::ifstream js(sidecar);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(js);
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(fmt::format("{}: {}", sidecar.string(), e.what()));
    }
    ApplySidecar(j, &log.meta, sidecar.string());
  }
  return log;
}

}  // namespace recap::estimation
