// recap.montecarlo, recap.tune and recap.estimate: the studies, tuning and estimation runs of
// the CLI, returning what their JSON files hold (built by the same library functions).
#include <fmt/format.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>
#include <stdlib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "bindings.h"
#include "convert.h"
#include "recap/estimation/estimate_io.h"
#include "recap/estimation/estimator.h"
#include "recap/estimation/observations.h"
#include "recap/optimization/minimize.h"
#include "recap/planner/metrics.h"
#include "recap/studies/error_estimate.h"
#include "recap/studies/runner.h"
#include "recap/studies/study.h"
#include "recap/studies/summary.h"
#include "recap/tuning/tuning.h"
#include "recap/tuning/tuning_io.h"
#include "run_without_gil.h"
#include "recap/common/units.h"

namespace recap::python {
namespace {

namespace fs = std::filesystem;

// --- montecarlo -------------------------------------------------------------------------

struct StudyResult {
  py::object summary, runs, folder;
  py::object error_estimate, error_estimate_runs;  // None without error_estimate
};

// A private folder under $TMPDIR for a study run without `out`, removed afterwards.
class TemporaryFolder {
 public:
  TemporaryFolder() {
    std::string pattern = (fs::temp_directory_path() / "recap-study-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr)
      throw std::runtime_error("montecarlo: cannot create a temporary folder in " +
                               fs::temp_directory_path().string());
    path_ = pattern;
  }
  ~TemporaryFolder() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  TemporaryFolder(const TemporaryFolder&) = delete;
  TemporaryFolder& operator=(const TemporaryFolder&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

StudyResult MonteCarlo(const std::string& study_path, int threads,
                       const std::optional<fs::path>& out, bool force, int64_t error_estimate) {
  if (threads < 0) throw py::value_error("montecarlo: threads must be >= 0 (0: every core)");
  if (error_estimate < 0) {
    throw py::value_error("montecarlo: error_estimate must be >= 0 (0: no estimate)");
  }
  const studies::Study study = studies::Study::FromFile(study_path);
  // Checked before the study runs: ValueError naming the allowed range.
  const std::vector<int64_t> estimate_samples =
      error_estimate > 0 ? studies::ErrorEstimateSamples(study.samples(), error_estimate)
                         : std::vector<int64_t>{};
  std::optional<TemporaryFolder> temporary;
  if (!out) temporary.emplace();
  const fs::path path = out ? *out : temporary->path() / "study";
  struct Work {
    nlohmann::json summary;
    Table runs;
    std::optional<nlohmann::json> estimate;
    Table estimate_runs;
  };
  std::atomic<bool> cancel{false};
  Work work = RunWithoutGil(
      [&] {
        studies::StudyFolder folder(study, path, force);
        studies::RunOptions run;
        run.threads = threads;
        run.cancel = &cancel;
        studies::RunStudy(study, folder, run);
        // As the CLI: summaries are written even when interrupted (a later run resumes).
        if (out) studies::WriteSummaries(study, folder);
        std::vector<studies::RunRow> rows = folder.Rows();
        Work w;
        w.summary = studies::StudySummary(study, rows);
        std::sort(rows.begin(), rows.end(),
                  [](const auto& a, const auto& b) { return a.sample < b.sample; });
        std::string csv = studies::CsvHeader(study);
        for (const studies::RunRow& row : rows) csv += studies::FormatRow(row);
        std::vector<std::string> integers = {"sample", "seed"};
        for (const planner::Metric& m : planner::RunMetrics())  // the counts
          if (m.integer) integers.push_back(m.name);
        w.runs = ParseCsv(csv, integers);
        // As the CLI's --error-estimate: after a study that ran to its end.
        if (!estimate_samples.empty() && !cancel.load()) {
          const auto estimates = studies::EstimateStudyError(study, estimate_samples, run);
          if (!cancel.load()) {
            if (out) studies::WriteErrorEstimate(study, estimates, path);
            w.estimate = studies::ErrorEstimateSummary(study, estimates);
            w.estimate_runs = ParseCsv(studies::ErrorEstimateCsv(estimates),
                                       {"sample", "same_outcome", "same_impacts"});
          }
        }
        return w;
      },
      &cancel);
  StudyResult r;
  r.summary = JsonToPython(work.summary);
  r.runs = TableToPython(std::move(work.runs));
  r.error_estimate = work.estimate ? JsonToPython(*work.estimate) : py::object(py::none());
  r.error_estimate_runs =
      work.estimate ? TableToPython(std::move(work.estimate_runs)) : py::object(py::none());
  r.folder = out ? py::object(py::str(out->string())) : py::object(py::none());
  return r;
}

// --- tune -------------------------------------------------------------------------------

struct TuneResult {
  py::object summary, history;
};

std::string ParameterNamed(const std::string& name, const char* argument) {
  try {
    return tuning::ParameterKey(name);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(fmt::format("tune: {}: {}", argument, e.what()));
  }
}

std::vector<double> Numbers(const py::handle& value, size_t count, const std::string& what) {
  std::vector<double> numbers;
  try {
    numbers = value.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
  }
  if (numbers.size() != count)
    throw py::value_error(fmt::format("tune: {}: expected {} numbers", what, count));
  return numbers;
}

double OrInfinity(const std::optional<double>& v) { return v ? *v : INFINITY; }

tuning::TargetSpread Spread(const py::dict& spread) {
  tuning::TargetSpread s;
  for (const auto& [key, value] : spread) {
    const std::string name = py::str(key);
    const double v = value.cast<double>();
    double* field = s.Named(name);
    if (field == nullptr)
      throw py::value_error(fmt::format(
          "tune: spread '{}': allowed names mass, inertia, friction, spin, offset", name));
    *field = v;
  }
  return s;
}

TuneResult Tune(const py::object& scenario_arg, const std::vector<std::string>& params,
                const py::dict& bounds, const std::string& algorithm, int max_evals, double xtol,
                double ftol, double global_fraction, double fd_step, uint64_t seed,
                std::optional<double> max_force, std::optional<double> max_torque,
                std::optional<double> max_attitude_deg, std::optional<std::string> study,
                int robust, const py::dict& spread, std::optional<double> quantile,
                uint64_t robust_seed, int threads, const py::dict& landscape, bool shorten) {
  const planner::ScenarioDocument doc = ScenarioArgument(scenario_arg);
  const planner::Scenario scenario = doc.Build();
  // What cli/tune_command.cc does with its flags, with the same defaults.
  tuning::TuningOptions t;
  std::vector<std::string> keys;
  for (const std::string& name : params) keys.push_back(ParameterNamed(name, "params"));
  t.parameters = tuning::RangesOf(keys);
  for (const auto& [key, value] : bounds) {
    const std::string name = py::str(key);
    const std::string k = ParameterNamed(name, "bounds");
    const std::vector<double> numbers = Numbers(value, 2, "bounds " + name + " (low, high)");
    if (!tuning::SetBounds(t.parameters, k, numbers[0], numbers[1]))
      throw py::value_error(fmt::format("tune: bounds: {} is not in params", name));
  }
  if (const tuning::ParameterRange* r = tuning::FirstWithoutBounds(t.parameters))
    throw py::value_error(fmt::format(
        "tune: params: {} has no tuning range in the schema: give bounds {{\"{}\": (low, high)}}",
        r->key, r->key));
  std::vector<tuning::LandscapeAxis> axes;
  for (const auto& [key, value] : landscape) {
    const std::string name = py::str(key);
    const std::vector<double> n = Numbers(value, 3, "landscape " + name + " (low, high, points)");
    if (n[2] < 1 || n[2] != std::floor(n[2]))
      throw py::value_error(
          fmt::format("tune: landscape {}: points must be a whole number >= 1", name));
    axes.push_back({{ParameterNamed(name, "landscape"), n[0], n[1]}, static_cast<int>(n[2])});
  }
  const double attitude_deg = OrInfinity(max_attitude_deg);
  t.constraints.max_contact_force = OrInfinity(max_force);
  t.constraints.max_joint_torque = OrInfinity(max_torque);
  t.constraints.max_base_attitude = attitude_deg * common::kDegToRad;
  if (study && !spread.empty())
    throw py::value_error("tune: study and spread: give one (spread is a shorthand for a study)");
  if (!spread.empty() && robust < 1)
    throw py::value_error("tune: spread needs robust = N (the number of samples)");
  if (robust > 0 && !study && spread.empty())
    throw py::value_error("tune: robust needs the samples' distributions: study or spread");
  if (study) {
    t.robust.study = std::make_shared<studies::Study>(studies::Study::FromFile(*study));
  } else if (!spread.empty()) {
    try {
      t.robust.study = std::make_shared<studies::Study>(
          tuning::SpreadStudy(doc, Spread(spread), robust, robust_seed));
    } catch (const std::invalid_argument& e) {
      throw py::value_error(fmt::format("tune: spread: {}", e.what()));
    }
  }
  t.robust.samples = robust;
  t.robust.quantile = quantile ? *quantile : -1;
  t.optimizer.algorithm = algorithm;
  t.optimizer.max_evaluations = max_evals;
  t.optimizer.xtol_rel = xtol;
  t.optimizer.ftol_rel = ftol;
  t.optimizer.global_fraction = global_fraction;
  t.optimizer.fd_step = fd_step;
  t.optimizer.seed = seed;
  t.threads = threads;
  t.shorten_runs = shorten;
  std::atomic<bool> cancel{false};
  t.cancel = &cancel;
  if (axes.empty()) {
    if (const std::string e = t.Validate(doc); !e.empty()) throw py::value_error("tune: " + e);
    const bool constrained = max_force || max_torque || max_attitude_deg;
    if (!optimization::IsKnownAlgorithm(algorithm, constrained))
      throw py::value_error(fmt::format(
          "tune: algorithm {}: unknown{}; allowed bobyqa, cobyla, sbplx, neldermead, direct-l, "
          "crs2, isres, mlsl, GLOBAL+LOCAL (e.g. direct-l+bobyqa), auto, ipopt",
          algorithm, constrained ? " or ignores the constraints (use cobyla, isres, "
                                   "isres+cobyla, auto or ipopt)" : ""));
  }
  nlohmann::json summary = tuning::TuneJson(doc.ToJson(), doc.source_name(), t, attitude_deg);
  struct Work {
    nlohmann::json summary;
    Table history;
  };
  Work work = RunWithoutGil(
      [&] {
        Work w;
        w.summary = std::move(summary);
        if (!axes.empty()) {
          const auto start = std::chrono::steady_clock::now();
          std::vector<tuning::ParameterRange> ranges;
          for (const tuning::LandscapeAxis& a : axes) ranges.push_back(a.range);
          const std::vector<tuning::TuningEvaluation> grid =
              tuning::EvaluateLandscape(doc, axes, t);
          tuning::AddLandscapeResult(
              &w.summary, grid, ranges,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
          const tuning::TuningEvaluation* best = &grid.front();
          for (const tuning::TuningEvaluation& e : grid)
            if (e.objective < best->objective) best = &e;
          w.summary["warnings"] = tuning::TuningWarnings(
              scenario, t.constraints.max_contact_force, t.constraints.max_joint_torque,
              attitude_deg, ranges, *best);
          w.history = ParseCsv(tuning::TuningHistoryCsv(grid, ranges),
                               {"index", "captured_samples", "samples", "stopped_samples"});
        } else {
          const tuning::TuningResult r = tuning::Tune(doc, t);
          tuning::AddTuneResult(&w.summary, r, t, attitude_deg, /*interrupted=*/false);
          w.summary["warnings"] = tuning::TuningWarnings(
              scenario, t.constraints.max_contact_force, t.constraints.max_joint_torque,
              attitude_deg, t.parameters, tuning::TunedPoint(r));
          w.history = ParseCsv(tuning::TuningHistoryCsv(r.history, t.parameters),
                               {"index", "captured_samples", "samples", "stopped_samples"});
        }
        return w;
      },
      &cancel);
  TuneResult r;
  r.summary = JsonToPython(work.summary);
  r.history = TableToPython(std::move(work.history));
  return r;
}

// --- estimate ---------------------------------------------------------------------------

struct EstimateResult {
  py::object summary, table, residuals;
};

// The CLI's range checks on its estimate options (cli/validators.h), by argument name.
double Checked(const std::optional<double>& v, double fallback, const char* name, bool strict) {
  if (!v) return fallback;
  if (!std::isfinite(*v) || (strict ? !(*v > 0) : !(*v >= 0)))
    throw py::value_error(fmt::format("estimate: {} must be a finite number {} 0, got {}", name,
                                      strict ? ">" : ">=", *v));
  return *v;
}

EstimateResult Estimate(const std::string& log_path, const py::object& estimate,
                        const std::string& loss, std::optional<double> loss_scale,
                        std::optional<double> sigma_position, std::optional<double> sigma_angle_deg,
                        std::optional<double> target_radius, std::optional<double> tip_radius,
                        std::optional<double> mass, std::optional<double> inertia,
                        std::optional<double> friction, std::optional<double> stiffness,
                        std::optional<double> damping, std::optional<double> regularization,
                        std::optional<double> start_mass, std::optional<double> start_inertia,
                        std::optional<double> start_friction,
                        std::optional<double> window_padding, std::optional<double> max_window,
                        bool independent_windows, std::optional<double> max_step,
                        std::optional<int> max_iterations) {
  // What cli/estimate_command.cc does with its flags; unset arguments keep the defaults of
  // estimation::EstimationOptions, which are the CLI's.
  estimation::EstimationOptions fit;
  std::string list;
  if (py::isinstance<py::str>(estimate)) {
    list = estimate.cast<std::string>();
  } else {
    // Appended piece by piece: "," + a temporary string trips GCC 12's false -Wrestrict
    // (its bug 105329) in the unity build.
    for (const py::handle item : estimate) {
      if (!list.empty()) list += ',';
      list += py::str(item).cast<std::string>();
    }
  }
  fit.estimate = estimation::ParseParameterList(list);
  fit.loss = estimation::ParseLoss(loss);
  fit.loss_scale = Checked(loss_scale, fit.loss_scale, "loss_scale", true);
  fit.sigma_position = Checked(sigma_position, fit.sigma_position, "sigma_position", true);
  // Degrees, as every angle a user types (the CLI's --sigma-angle-deg).
  fit.sigma_angle = Checked(sigma_angle_deg, fit.sigma_angle, "sigma_angle_deg", true);
  if (sigma_angle_deg) fit.sigma_angle *= common::kDegToRad;
  fit.target_radius = Checked(target_radius, fit.target_radius, "target_radius", true);
  if (tip_radius) {
    const double r = Checked(tip_radius, NAN, "tip_radius", true);
    fit.tip_radius = {r, r};
  }
  fit.fixed.mass = Checked(mass, fit.fixed.mass, "mass", true);
  fit.fixed.inertia = Checked(inertia, fit.fixed.inertia, "inertia", true);
  fit.fixed.friction = Checked(friction, fit.fixed.friction, "friction", false);
  fit.fixed.stiffness = Checked(stiffness, fit.fixed.stiffness, "stiffness", true);
  fit.fixed.damping = Checked(damping, fit.fixed.damping, "damping", false);
  fit.fixed.regularization =
      Checked(regularization, fit.fixed.regularization, "regularization", true);
  fit.initial.mass = Checked(start_mass, fit.initial.mass, "start_mass", true);
  fit.initial.inertia = Checked(start_inertia, fit.initial.inertia, "start_inertia", true);
  fit.initial.friction = Checked(start_friction, fit.initial.friction, "start_friction", false);
  fit.window_padding = Checked(window_padding, fit.window_padding, "window_padding", true);
  fit.max_window = Checked(max_window, fit.max_window, "max_window", true);
  fit.link_windows = !independent_windows;
  if (max_step) {
    if (!(*max_step >= 1e-5 && *max_step <= 0.1))
      throw py::value_error(
          fmt::format("estimate: max_step {} is not allowed: 1e-05 to 0.1 [s]", *max_step));
    fit.max_step = *max_step;
  }
  if (max_iterations) {
    if (*max_iterations <= 0)
      throw py::value_error(
          fmt::format("estimate: max_iterations must be > 0, got {}", *max_iterations));
    fit.max_iterations = *max_iterations;
  }
  const estimation::ObservationLog log = estimation::ReadObservationLog(log_path);
  struct Work {
    nlohmann::json summary;
    std::string table;
    Table residuals;
  };
  // Ceres has no cancel flag: Ctrl-C takes effect when the fit returns.
  Work work = RunWithoutGil(
      [&] {
        const estimation::EstimationResult r = estimation::Estimate(log, fit);
        Work w;
        w.summary = estimation::EstimateJson(r, log, fit);
        w.table = estimation::EstimateMarkdown(r);
        w.residuals = ParseCsv(estimation::ResidualsCsv(r), {"window"});
        return w;
      },
      nullptr);
  EstimateResult r;
  r.summary = JsonToPython(work.summary);
  r.table = py::str(work.table);
  r.residuals = TableToPython(std::move(work.residuals));
  return r;
}

}  // namespace

void BindStudies(py::module_& m) {
  py::class_<StudyResult>(m, "StudyResult", R"doc(
What `recap montecarlo` writes, in memory:
  summary  dict, the content of summary.json (success rate and its Wilson interval, t_c
           percentiles, outcomes, rank correlations)
  runs     dict {column: numpy array} with the columns of runs.csv, sorted by sample
  folder   the result folder (None when the study ran in a temporary folder)
  error_estimate       dict, the content of error_estimate.json (None without error_estimate)
  error_estimate_runs  dict {column: numpy array} with the columns of error_estimate.csv
)doc")
      .def_readonly("summary", &StudyResult::summary)
      .def_readonly("runs", &StudyResult::runs)
      .def_readonly("folder", &StudyResult::folder)
      .def_readonly("error_estimate", &StudyResult::error_estimate)
      .def_readonly("error_estimate_runs", &StudyResult::error_estimate_runs)
      .def("__repr__", [](const StudyResult& r) {
        return fmt::format("<recap.StudyResult {} samples>",
                           py::len(r.runs.cast<py::dict>()["sample"]));
      });
  m.def("montecarlo", &MonteCarlo, py::arg("study"), py::arg("threads") = 0,
        py::arg("out") = py::none(), py::arg("force") = false, py::arg("error_estimate") = 0,
        R"doc(
Run a Monte-Carlo study file, as `recap montecarlo STUDY`, and return a recap.StudyResult.

  threads  worker threads (0: every core); the numbers do not depend on it
  out      a result folder to write (runs.csv, summary.json, ...), resumed when it holds
           the same study, as the CLI's --out; None: a temporary folder, removed after
  force    discard the folder's rows and start afresh (--force)
  error_estimate  N > 0: after the study, N samples spread over it run again at a hundredth
           of their tolerances, as the CLI's --error-estimate N (error_estimate.csv and .json
           with `out`); ValueError unless 0 <= N <= the study's samples

Ctrl-C stops the study within one sample per thread and raises KeyboardInterrupt; with
`out` the finished rows and the summaries are kept, and the same call resumes.
)doc");

  py::class_<TuneResult>(m, "TuneResult", R"doc(
What `recap tune` writes, in memory:
  summary  dict, the content of tune.json (best parameters, objective, t_c, constraints,
           evaluations, options, the scenario)
  history  dict {column: numpy array}: history.csv (landscape.csv for a grid)
)doc")
      .def_readonly("summary", &TuneResult::summary)
      .def_readonly("history", &TuneResult::history)
      .def("__repr__", [](const TuneResult& r) {
        return fmt::format("<recap.TuneResult {}>",
                           py::repr(r.summary["best"]).cast<std::string>());
      });
  m.def("tune", &Tune, py::arg("scenario"),
        py::arg("params") = std::vector<std::string>{"control.theta_h_deg", "control.k_h"},
        py::arg("bounds") = py::dict(), py::arg("algorithm") = "auto", py::arg("max_evals") = 60,
        py::arg("xtol") = 1e-4, py::arg("ftol") = 1e-6, py::arg("global_fraction") = 0.7,
        py::arg("fd_step") = 2e-3, py::arg("seed") = 1, py::arg("max_force") = py::none(),
        py::arg("max_torque") = py::none(), py::arg("max_attitude_deg") = py::none(),
        py::arg("study") = py::none(), py::arg("robust") = 0, py::arg("spread") = py::dict(),
        py::arg("quantile") = py::none(),
        py::arg("robust_seed") = 1, py::arg("threads") = 0, py::arg("landscape") = py::dict(),
        py::arg("shorten") = true, R"doc(
Tune the controller, as `recap tune` (docs/tuning.md), and return a recap.TuneResult.

The arguments are the CLI's options with the same defaults: params (scenario keys or the
aliases theta_p, theta_h, k_h, approach_speed; default ["control.theta_h_deg",
"control.k_h"]); bounds {"control.theta_h_deg": (10, 80)} (file units); algorithm;
max_evals; xtol; ftol; global_fraction; fd_step; seed; max_force [N], max_torque [N m],
max_attitude_deg [deg] (constraints, None: none); study (a study file: the objective over its
[distributions]), robust (N samples), spread {"mass": 0.1, ...} (the shorthand study),
quantile (None: the mean), robust_seed (of the spread study); threads; landscape
{"theta_h": (10, 80, 15), ...} evaluates a grid instead; shorten=False is --no-shorten.
Ctrl-C stops and raises KeyboardInterrupt.
)doc");

  py::class_<EstimateResult>(m, "EstimateResult", R"doc(
What `recap estimate` writes, in memory:
  summary    dict, the content of estimate.json
  table      str, estimate.md (parameter, value, sd, truth, error)
  residuals  dict {column: numpy array}: residuals.csv
)doc")
      .def_readonly("summary", &EstimateResult::summary)
      .def_readonly("table", &EstimateResult::table)
      .def_readonly("residuals", &EstimateResult::residuals)
      .def("__repr__", [](const EstimateResult& r) { return py::str(r.table); });
  m.def("estimate", &Estimate, py::arg("log"), py::arg("estimate") = "mass,inertia,friction",
        py::arg("loss") = "huber", py::arg("loss_scale") = py::none(),
        py::arg("sigma_position") = py::none(), py::arg("sigma_angle_deg") = py::none(),
        py::arg("target_radius") = py::none(), py::arg("tip_radius") = py::none(),
        py::arg("mass") = py::none(), py::arg("inertia") = py::none(),
        py::arg("friction") = py::none(), py::arg("stiffness") = py::none(),
        py::arg("damping") = py::none(), py::arg("regularization") = py::none(),
        py::arg("start_mass") = py::none(), py::arg("start_inertia") = py::none(),
        py::arg("start_friction") = py::none(), py::arg("window_padding") = py::none(),
        py::arg("max_window") = py::none(), py::arg("independent_windows") = false,
        py::arg("max_step") = py::none(), py::arg("max_iterations") = py::none(), R"doc(
Fit the target to an observation log, as `recap estimate LOG` (docs/estimation.md), and
return a recap.EstimateResult.

The keyword arguments are the CLI's options, spelled with underscores (loss_scale for
--loss-scale, start_mass for --start-mass, independent_windows=True for
--independent-windows); None keeps the CLI's default. A log without any impact raises
ValueError. Ctrl-C takes effect when the fit returns (Ceres cannot be stopped midway).
)doc");
}

}  // namespace recap::python
