#include "recap/estimation/estimate_io.h"

#include <fmt/core.h>

#include <cmath>

namespace recap::estimation {
namespace {

nlohmann::json NumberOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }

std::string Cell(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : ""; }

double ErrorPercent(const ParameterEstimate& p) {
  if (!p.identifiable || !std::isfinite(p.truth) || p.truth == 0.0) return NAN;
  return 100.0 * (p.value - p.truth) / p.truth;
}

const char* LossName(LossKind k) {
  switch (k) {
    case LossKind::kHuber:
      return "huber";
    case LossKind::kCauchy:
      return "cauchy";
    case LossKind::kNone:
      return "none";
  }
  return "none";
}

}  // namespace

nlohmann::json EstimateJson(const EstimationResult& r, const ObservationLog& log,
                            const EstimationOptions& options) {
  nlohmann::json j;
  nlohmann::json params = nlohmann::json::object();
  std::vector<std::string> names;
  for (const ParameterEstimate& p : r.parameters) {
    names.emplace_back(ParameterName(p.parameter));
    nlohmann::json e;
    e["unit"] = ParameterUnit(p.parameter);
    e["identifiable"] = p.identifiable;
    if (!p.identifiable) e["reason"] = p.reason;
    e["value"] = NumberOrNull(p.value);
    e["sd"] = NumberOrNull(p.sd);
    e["truth"] = NumberOrNull(p.truth);
    e["error_percent"] = NumberOrNull(ErrorPercent(p));
    e["error_in_sd"] =
        NumberOrNull(std::isfinite(p.truth) ? (p.value - p.truth) / p.sd : NAN);
    params[ParameterName(p.parameter)] = e;
  }
  j["parameters"] = params;
  nlohmann::json corr = nlohmann::json::array();
  for (int a = 0; a < r.correlation.rows(); ++a) {
    nlohmann::json row = nlohmann::json::array();
    for (int b = 0; b < r.correlation.cols(); ++b) row.push_back(NumberOrNull(r.correlation(a, b)));
    corr.push_back(row);
  }
  j["correlation"] = {{"order", names}, {"matrix", corr}};
  nlohmann::json held = nlohmann::json::object();
  for (int i = 0; i < kNumParameters; ++i) {
    const Parameter p = static_cast<Parameter>(i);
    if (std::isfinite(Get(r.held, p))) held[ParameterName(p)] = Get(r.held, p);
  }
  held["regularization"] = r.held.regularization;
  j["held_fixed"] = held;
  nlohmann::json start = nlohmann::json::object();
  for (const ParameterEstimate& p : r.parameters) {
    start[ParameterName(p.parameter)] = NumberOrNull(Get(r.start, p.parameter));
  }
  j["start"] = start;
  nlohmann::json windows = nlohmann::json::array();
  for (const ImpactWindow& w : r.windows) {
    windows.push_back({{"start_s", w.start}, {"end_s", w.end}, {"samples", w.samples},
                       {"max_observed_gap_m", w.max_gap}, {"linked_to_next", w.linked},
                       {"continuity_defect_sigma", w.linked ? nlohmann::json(w.defect)
                                                            : nlohmann::json(nullptr)}});
  }
  j["windows"] = windows;
  j["fit"] = {{"initial_cost", r.initial_cost},
              {"final_cost", r.final_cost},
              {"iterations", r.iterations},
              {"converged", r.converged},
              {"solver", r.solver_report},
              {"residuals", r.num_residuals},
              {"reduced_chi2", r.reduced_chi2},
              {"sigma_position_m", r.sigma_position},
              {"sigma_angle_rad", r.sigma_angle},
              {"sigma_source", r.sigma_source},
              {"loss", LossName(options.loss)},
              {"loss_scale", options.loss_scale},
              {"wall_time_s", r.wall_time}};
  j["notes"] = r.notes;
  j["log"] = {{"samples", log.samples.size()},
              {"scenario", log.meta.scenario},
              {"rate_hz", NumberOrNull(log.meta.rate_hz)}};
  return j;
}

std::string EstimateCsv(const EstimationResult& r) {
  std::string out = "parameter,unit,identifiable,value,sd,truth,error_percent\n";
  for (const ParameterEstimate& p : r.parameters) {
    out += fmt::format("{},{},{},{},{},{},{}\n", ParameterName(p.parameter),
                       ParameterUnit(p.parameter), p.identifiable ? 1 : 0, Cell(p.value),
                       Cell(p.sd), Cell(p.truth), Cell(ErrorPercent(p)));
  }
  return out;
}

std::string EstimateMarkdown(const EstimationResult& r) {
  std::string out =
      "| parameter | value | sd | truth | error % |\n"
      "| --- | --- | --- | --- | --- |\n";
  for (const ParameterEstimate& p : r.parameters) {
    const std::string name =
        fmt::format("{} [{}]", ParameterName(p.parameter), ParameterUnit(p.parameter));
    if (!p.identifiable) {
      out += fmt::format("| {} | not identifiable ({}) | | {} | |\n", name, p.reason,
                         Cell(p.truth));
      continue;
    }
    const double err = ErrorPercent(p);
    out += fmt::format("| {} | {} | {} | {} | {} |\n", name, Cell(p.value), Cell(p.sd),
                       Cell(p.truth), std::isfinite(err) ? fmt::format("{:+.3f}", err) : "");
  }
  return out;
}

std::string ResidualsCsv(const EstimationResult& r) {
  std::string out = "t_s,residual_x,residual_y,residual_theta\n";
  for (const PoseResidual& p : r.residuals) {
    out += fmt::format("{:.6f},{:.6g},{:.6g},{:.6g}\n", p.t, p.x, p.y, p.theta);
  }
  return out;
}

}  // namespace recap::estimation
