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
    // Not converged: whether the log identifies the parameter is not known.
    e["identifiable"] = p.converged ? nlohmann::json(p.identifiable) : nlohmann::json(nullptr);
    if (!p.identifiable) e["reason"] = p.reason;
    e["value"] = NumberOrNull(p.value);
    e["sd"] = NumberOrNull(p.sd);
    e["interval_95"] = {
        {"profile", {NumberOrNull(p.profile_lower), NumberOrNull(p.profile_upper)}},
        {"covariance",
         {NumberOrNull(p.value - 1.96 * p.sd), NumberOrNull(p.value + 1.96 * p.sd)}},
        {"agree", p.profile_agrees}};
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
  j["outcome"] = OutcomeName(r.outcome);
  nlohmann::json starts = nlohmann::json::array();
  for (const StartRecord& st : r.starts) {
    nlohmann::json from = nlohmann::json::object();
    for (const ParameterEstimate& p : r.parameters) {
      from[ParameterName(p.parameter)] = NumberOrNull(Get(st.start, p.parameter));
    }
    starts.push_back({{"start", from},
                      {"max_window_s", st.max_window},
                      {"converged", st.converged},
                      {"final_cost", NumberOrNull(st.final_cost)},
                      {"iterations", st.iterations},
                      {"minimum", st.minimum >= 0 ? nlohmann::json(st.minimum)
                                                  : nlohmann::json(nullptr)}});
  }
  j["starts"] = starts;
  j["max_window_s"] = r.max_window;
  nlohmann::json minima = nlohmann::json::array();
  for (const LocalMinimum& m : r.minima) {
    nlohmann::json at = nlohmann::json::object();
    for (const ParameterEstimate& p : r.parameters) {
      at[ParameterName(p.parameter)] = NumberOrNull(Get(m.params, p.parameter));
    }
    minima.push_back({{"cost", m.cost}, {"delta_chi2", m.delta_chi2}, {"parameters", at},
                      {"starts", m.starts}});
  }
  j["minima"] = minima;
  nlohmann::json combos = nlohmann::json::array();
  for (const DeterminedCombination& d : r.combinations) {
    combos.push_back({{"combination", CombinationName(d)},
                      {"correlation", d.correlation},
                      {"value", d.value},
                      {"relative_sd", d.relative_sd}});
  }
  j["determined_combinations"] = combos;
  j["warnings"] = r.warnings;
  j["notes"] = r.notes;
  j["log"] = {{"samples", log.samples.size()},
              {"skipped_dropout_lines", log.skipped_lines},
              {"angles_in_degrees", log.angles_in_degrees},
              {"scenario", log.meta.scenario},
              {"rate_hz", NumberOrNull(log.meta.rate_hz)}};
  return j;
}

std::string CombinationName(const DeterminedCombination& d) {
  return fmt::format("{}{}{}", ParameterName(d.a), d.ratio ? "/" : "*", ParameterName(d.b));
}

std::string EstimateCsv(const EstimationResult& r) {
  std::string out =
      "parameter,unit,identifiable,value,sd,truth,error_percent,profile_lower_95,"
      "profile_upper_95\n";
  for (const ParameterEstimate& p : r.parameters) {
    out += fmt::format("{},{},{},{},{},{},{},{},{}\n", ParameterName(p.parameter),
                       ParameterUnit(p.parameter), p.identifiable ? 1 : 0, Cell(p.value),
                       Cell(p.sd), Cell(p.truth), Cell(ErrorPercent(p)), Cell(p.profile_lower),
                       Cell(p.profile_upper));
  }
  return out;
}

std::string EstimateMarkdown(const EstimationResult& r) {
  std::string out =
      "| parameter | value | sd | 95 % interval (profile) | truth | error % |\n"
      "| --- | --- | --- | --- | --- | --- |\n";
  for (const ParameterEstimate& p : r.parameters) {
    const std::string name =
        fmt::format("{} [{}]", ParameterName(p.parameter), ParameterUnit(p.parameter));
    if (!p.converged) {
      out += fmt::format("| {} | no estimate: {} | | | {} | |\n", name, p.reason, Cell(p.truth));
      continue;
    }
    if (!p.identifiable) {
      out += fmt::format("| {} | not identifiable ({}) | | | {} | |\n", name, p.reason,
                         Cell(p.truth));
      continue;
    }
    const double err = ErrorPercent(p);
    const std::string interval =
        std::isfinite(p.profile_lower) && std::isfinite(p.profile_upper)
            ? fmt::format("[{}, {}]{}", Cell(p.profile_lower), Cell(p.profile_upper),
                          p.profile_agrees ? "" : " (not +-1.96 sd)")
            : "";
    out += fmt::format("| {} | {} | {} | {} | {} | {} |\n", name, Cell(p.value), Cell(p.sd),
                       interval, Cell(p.truth),
                       std::isfinite(err) ? fmt::format("{:+.3f}", err) : "");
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
