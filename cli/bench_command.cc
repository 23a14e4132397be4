// `recap bench [--quick | --smoke] [--repeat N] [--out FILE]`: end-to-end figures on this machine.
//
// Simulations are timed in this process (median, min and max over the repetitions);
// Monte-Carlo, tuning and estimation are timed as child `recap` processes on inputs written
// to a temporary folder, so each figure is what a user's command costs.
#include <fmt/core.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "commands.h"
#include "recap/common/output.h"
#include "recap/estimation/estimator.h"
#include "recap/estimation/observations.h"
#include "recap/integrators/integrator.h"
#include "recap/planner/observation_log.h"
#include "recap/planner/scenario.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"
#include "recap/common/units.h"

extern char** environ;

namespace recap::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchOptions {
  bool quick = false;
  bool smoke = false;  // every figure's command at the smallest budgets: a check, not figures
  int repeat = 5;
  std::string out = "results/bench.json";
  bool force = false;
  // --coverage: the estimator's interval coverage instead of the speed figures.
  bool coverage = false;
  int seeds = 20;
  int starts = 5;
  int threads = 0;
};

// The speed targets of issue 16, printed beside the figures.
constexpr double kSimulationTarget = 10e-3;  // paper-simulation, median wall time [s]
constexpr double kMonteCarloTarget = 150.0;  // runs/s on 2 threads
constexpr double kRobustTuneTarget = 15.0;   // the robust tuning run [s]

struct Timing {
  double median = 0, min = 0, max = 0;
};

Timing Summarize(std::vector<double> t) {
  std::sort(t.begin(), t.end());
  Timing s;
  s.min = t.front();
  s.max = t.back();
  const size_t n = t.size();
  s.median = n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
  return s;
}

nlohmann::json ToJson(const Timing& t) {
  return {{"median_s", t.median}, {"min_s", t.min}, {"max_s", t.max}};
}

struct SimulationFigure {
  std::string integrator;
  double rk4_step = 0.0;
  planner::RunResult result;
  Timing wall;
};

SimulationFigure TimeSimulation(const planner::Scenario& s, int repeat, const std::string& name) {
  planner::SimulationOptions o;
  o.record_samples = false;
  SimulationFigure f;
  f.integrator = name;
  f.rk4_step = s.integrator.kind == integrators::IntegratorKind::kRk4 ? s.integrator.rk4_step : 0.0;
  std::vector<double> walls;
  for (int i = 0; i < repeat; ++i) {
    f.result = planner::Simulate(s, o);
    walls.push_back(f.result.wall_time);
  }
  f.wall = Summarize(walls);
  return f;
}

// Runs this executable with `args`; returns the wall time, throws if it fails.
double TimeChild(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  std::string self = fs::read_symlink("/proc/self/exe").string();
  argv.push_back(self.data());
  std::vector<std::string> copy = args;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto start = Clock::now();
  pid_t pid = 0;
  if (posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    throw std::runtime_error("bench: cannot start " + self);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::string cmd = "recap";
    for (const auto& a : args) cmd += " " + a;
    throw std::runtime_error("bench: '" + cmd + "' failed with status " + std::to_string(status));
  }
  return wall;
}

// ---- `recap bench --coverage`: how often the estimator's 95 % intervals hold -----------
//
// Three scenes (the paper's target, a heavier one with less friction, a lighter one with
// more), each simulated once and observed at 100 Hz with 1 mm and 0.5 deg of noise from
// seeds 1..N; every log is fitted with the default options (but --starts) and the truth is
// checked against the profile-likelihood 95 % interval and the covariance's +- 1.96 sd.
struct CoverageScene {
  std::string name;
  double mass, inertia, friction;
};

struct CoverageFit {
  bool converged = false;
  std::array<double, 3> value{}, sd{}, lower{}, upper{};
  double wall = 0.0;
  int warnings = 0;
  std::string outcome = "error";
  std::vector<std::string> messages;  // warnings and notes
};

void RunCoverage(const BenchOptions& opts) {
  if (opts.seeds < 1) throw UsageError("--seeds must be at least 1");
  const fs::path out(opts.out);
  if (fs::exists(out) && !opts.force) {
    throw UsageError("'" + out.string() + "' exists: choose another --out or pass --force");
  }
  const std::vector<CoverageScene> scenes = {{"paper", 50.0, 3.0625, 0.10},
                                             {"heavier", 65.0, 4.2, 0.08},
                                             {"lighter", 35.0, 2.0, 0.15}};
  const int threads = opts.threads > 0
                          ? opts.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  nlohmann::json report;
  report["machine"] = {{"cores", std::thread::hardware_concurrency()}};
  report["seeds"] = opts.seeds;
  report["starts"] = opts.starts;
  report["noise"] = {{"position_m", 1e-3}, {"angle_rad", 0.5 * common::kDegToRad}};
  const char* names[3] = {"mass", "inertia", "friction"};
  fmt::print("{:<8} {:>5} {:>9} | {:>22} | {:>22} | {:>22} | {:>7}\n", "scene", "fits",
             "estimated", "mass: profile/cov/max|z|", "inertia", "friction", "s/fit");
  bool met = true;
  for (const CoverageScene& scene : scenes) {
    planner::Scenario sc = planner::PaperSimulationScenario();
    sc.name = "paper-simulation-" + scene.name;
    sc.model.target.mass = scene.mass;
    sc.model.target.inertia = scene.inertia;
    sc.model.contact.friction = scene.friction;
    sc.run.output_rate = 100.0;
    const planner::RunResult run = planner::Simulate(sc);
    std::vector<CoverageFit> fits(opts.seeds);
    std::atomic<int> next{0};
    auto worker = [&] {
      for (int k = next++; k < opts.seeds; k = next++) {
        planner::ObservationOptions o;
        o.rate_hz = 100.0;
        o.noise_position = 1e-3;
        o.noise_angle = 0.5 * common::kDegToRad;
        o.seed = static_cast<std::uint64_t>(k + 1);
        estimation::ObservationLog log =
            estimation::ParseObservationCsv(planner::ObservationCsv(run, sc, o), sc.name);
        estimation::ApplySidecar(planner::ObservationSidecar(sc, o), &log.meta);
        estimation::EstimationOptions eo;
        eo.starts = opts.starts;
        eo.threads = 1;
        CoverageFit& f = fits[k];
        try {
          const estimation::EstimationResult r = estimation::Estimate(log, eo);
          f.converged = r.outcome == estimation::Outcome::kEstimated;
          f.outcome = estimation::OutcomeName(r.outcome);
          f.wall = r.wall_time;
          f.warnings = static_cast<int>(r.warnings.size());
          f.messages = r.warnings;
          f.messages.insert(f.messages.end(), r.notes.begin(), r.notes.end());
          for (int i = 0; i < 3 && f.converged; ++i) {
            const estimation::ParameterEstimate& p = r.parameters[i];
            f.value[i] = p.value;
            f.sd[i] = p.sd;
            f.lower[i] = p.profile_lower;
            f.upper[i] = p.profile_upper;
          }
        } catch (const std::invalid_argument&) {
          f.converged = false;
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < std::min(threads, opts.seeds); ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();
    const std::array<double, 3> truth{scene.mass, scene.inertia, scene.friction};
    nlohmann::json js;
    js["truth"] = {{"mass_kg", scene.mass}, {"inertia_kg_m2", scene.inertia},
                   {"friction", scene.friction}};
    js["outcome"] = run.outcome == planner::Outcome::kCaptured ? "captured" : "not captured";
    int converged = 0;
    double wall = 0.0;
    std::array<int, 3> in_profile{}, in_cov{};
    std::array<double, 3> worst{};
    nlohmann::json per_seed = nlohmann::json::array();
    for (int k = 0; k < opts.seeds; ++k) {
      const CoverageFit& f = fits[k];
      nlohmann::json row = {{"seed", k + 1}, {"outcome", f.outcome}, {"wall_time_s", f.wall},
                            {"warnings", f.warnings}, {"messages", f.messages}};
      if (f.converged) {
        ++converged;
        wall += f.wall;
        for (int i = 0; i < 3; ++i) {
          const double z = (f.value[i] - truth[i]) / f.sd[i];
          // A side that could not be completed (NAN) counts as a miss.
          in_profile[i] += truth[i] >= f.lower[i] && truth[i] <= f.upper[i];
          in_cov[i] += std::abs(z) <= 1.96;
          worst[i] = std::max(worst[i], std::abs(z));
          auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; };
          row[names[i]] = {{"value", f.value[i]}, {"sd", f.sd[i]}, {"z", z},
                           {"profile_95", {number(f.lower[i]), number(f.upper[i])}}};
        }
      }
      per_seed.push_back(row);
    }
    js["fits"] = per_seed;
    js["estimated"] = converged;
    std::string cells[3];
    for (int i = 0; i < 3; ++i) {
      const double profile = converged ? 100.0 * in_profile[i] / converged : 0.0;
      const double cov = converged ? 100.0 * in_cov[i] / converged : 0.0;
      js["coverage_percent"][names[i]] = {{"profile", profile}, {"covariance", cov},
                                          {"max_abs_z", worst[i]}};
      cells[i] = fmt::format("{:.0f} % / {:.0f} % / {:.1f}", profile, cov, worst[i]);
      met = met && profile >= 90.0 && worst[i] <= 4.0;
    }
    met = met && converged == opts.seeds;
    fmt::print("{:<8} {:>5} {:>9} | {:>22} | {:>22} | {:>22} | {:>7.1f}\n", scene.name,
               opts.seeds, converged, cells[0], cells[1], cells[2],
               converged ? wall / converged : 0.0);
    report["scenes"][scene.name] = js;
  }
  report["target"] = {{"coverage_percent_at_least", 90}, {"max_abs_z_at_most", 4},
                      {"met", met}};
  fmt::print("target (every fit estimated, >= 90 % profile coverage, no |z| > 4): {}\n",
             met ? "met" : "MISSED");
  if (out.has_parent_path()) fs::create_directories(out.parent_path());
  common::WriteFileAtomically(out, report.dump(2) + "\n");
  fmt::print("figures written to {}\n", out.string());
}

void RunBench(const BenchOptions& opts) {
  if (opts.coverage) {
    RunCoverage(opts);
    return;
  }
  if (opts.repeat < 1) throw UsageError("--repeat must be at least 1");
  // --smoke runs every command the figures come from at budgets of seconds, so a test can
  // prove the bench runs (its times are not measurements); it implies --quick.
  const bool quick = opts.quick || opts.smoke;
  const int repeat = quick ? 1 : opts.repeat;
  const fs::path out(opts.out);
  if (fs::exists(out) && !opts.force) {
    throw UsageError("'" + out.string() + "' exists: choose another --out or pass --force");
  }
  // A target is judged on real budgets only.
  const auto verdict = [&](bool met) -> std::string {
    return opts.smoke ? "not judged (--smoke)" : met ? "met" : "MISSED";
  };
  const auto met_json = [&](bool met) {
    return opts.smoke ? nlohmann::json() : nlohmann::json(met);
  };
  nlohmann::json report;
  report["machine"] = {{"cores", std::thread::hardware_concurrency()}};
  report["quick"] = quick;
  report["smoke"] = opts.smoke;
  report["repetitions"] = repeat;
  // Which SUNDIALS the figures were taken with (scripts/build-sundials' or Debian's -O0 build).
  const std::string sundials = integrators::SundialsLibrary();
  report["sundials"] = sundials;
  fmt::print("{}\n", sundials);
  // and whether recap itself was compiled with profile feedback (scripts/build-pgo)
  report["profile_guided_optimisation"] = ProfileGuidedOptimisation();
  fmt::print("profile-guided optimisation: {}\n", ProfileGuidedOptimisation());

  // 1. paper-simulation with each integrator.
  const planner::Scenario base = planner::PaperSimulationScenario();
  std::vector<SimulationFigure> sims;
  sims.push_back(TimeSimulation(base, repeat, "cvode"));
  const double t_ref = sims.front().result.capture_time;
  planner::Scenario dq = base;  // the same without the exact Jacobian
  dq.integrator.system_jacobian = false;
  sims.push_back(TimeSimulation(dq, repeat, "cvode-dq"));
  planner::Scenario erk = base;
  erk.integrator.kind = integrators::IntegratorKind::kArkodeErk;
  sims.push_back(TimeSimulation(erk, repeat, "arkode-erk"));
  // RK4: the largest step (halving from 4 ms) whose t_c is within 1e-3 s of CVODE's.
  planner::Scenario rk4 = base;
  rk4.integrator.kind = integrators::IntegratorKind::kRk4;
  for (double h = 4e-3; h > 1e-4; h /= 2) {
    rk4.integrator.rk4_step = h;
    SimulationFigure f = TimeSimulation(rk4, 1, "rk4");
    if (f.result.outcome == planner::Outcome::kCaptured &&
        std::abs(f.result.capture_time - t_ref) < 1e-3) {
      sims.push_back(repeat > 1 ? TimeSimulation(rk4, repeat, "rk4") : f);
      break;
    }
  }
  fmt::print("{:<12} {:>9} {:>11} {:>9} {:>9} {:>9} {:>12} {:>9}\n", "integrator", "step",
             "t_c [s]", "wall ms", "min ms", "max ms", "rhs evals", "steps");
  for (const auto& f : sims) {
    fmt::print("{:<12} {:>9} {:>11.6f} {:>9.1f} {:>9.1f} {:>9.1f} {:>12} {:>9}\n", f.integrator,
               f.rk4_step > 0 ? fmt::format("{:g}", f.rk4_step) : "adaptive",
               f.result.capture_time, 1e3 * f.wall.median, 1e3 * f.wall.min, 1e3 * f.wall.max,
               f.result.stats.rhs_evaluations, f.result.stats.steps);
    report["simulation"].push_back({{"integrator", f.integrator},
                                    {"rk4_step_s", f.rk4_step},
                                    {"capture_time_s", f.result.capture_time},
                                    {"wall_time", ToJson(f.wall)},
                                    {"rhs_evaluations", f.result.stats.rhs_evaluations},
                                    {"steps", f.result.stats.steps},
                                    {"jacobian_evaluations", f.result.stats.jacobian_evaluations}});
  }

  const bool sim_met = sims.front().wall.median <= kSimulationTarget;
  fmt::print("target: paper-simulation (cvode) <= {:.0f} ms median on one core: {} ({:.1f} ms)\n",
             1e3 * kSimulationTarget, verdict(sim_met), 1e3 * sims.front().wall.median);
  report["targets"]["simulation"] = {{"target_s", kSimulationTarget},
                                     {"median_s", sims.front().wall.median},
                                     {"met", met_json(sim_met)}};

  // The state derivative with and without the Jacobian.
  const planner::OdeCost ode = planner::MeasureOdeCost(base, opts.smoke ? 50
                                                             : quick    ? 2000
                                                                        : 20000);
  fmt::print("state derivative ({} unknowns): {:.2f} us; with the exact Jacobian: {:.2f} us "
             "more ({:.1f} right-hand sides; difference quotients cost {})\n",
             ode.size, 1e6 * ode.rhs_s, 1e6 * ode.jacobian_s, ode.jacobian_s / ode.rhs_s, ode.size);
  report["state_derivative"] = {{"unknowns", ode.size},
                                {"rhs_cpu_s", ode.rhs_s},
                                {"jacobian_cpu_s", ode.jacobian_s}};

  // 2-4. Monte-Carlo, tuning and estimation as child processes on inputs in a temp folder.
  const fs::path tmp = fs::temp_directory_path() / ("recap-bench-" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{tmp};
  common::WriteFileAtomically(tmp / "paper.toml",
                               planner::ScenarioDocument::FromScenario(base).ToToml());
  const int samples = opts.smoke ? 2 : quick ? 20 : 200;
  const int robust_samples = opts.smoke ? 2 : 32;
  // Around paper-simulation: the Monte-Carlo figure's study, and the robust tuning's (32).
  const auto study_text = [](int n) {
    return fmt::format(
        "[study]\nscenario = \"paper.toml\"\nsamples = {}\nseed = 7\n\n[distributions]\n"
        "\"target.mass\" = {{ dist = \"normal\", mean = 50.0, sd = 5.0 }}\n"
        "\"target.spin_deg_s\" = {{ dist = \"uniform\", min = 8.0, max = 12.0 }}\n"
        "\"contact.friction\" = {{ dist = \"uniform\", min = 0.08, max = 0.12 }}\n",
        n);
  };
  common::WriteFileAtomically(tmp / "study.toml", study_text(samples));
  common::WriteFileAtomically(tmp / "robust.study.toml", study_text(robust_samples));
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  nlohmann::json mc;
  for (unsigned threads : {1u, cores}) {
    const double wall = TimeChild({"montecarlo", (tmp / "study.toml").string(), "--out",
                                   (tmp / ("mc" + std::to_string(threads))).string(), "--threads",
                                   std::to_string(threads), "--quiet"});
    mc[std::to_string(threads) + "_threads"] = {{"wall_time_s", wall},
                                                {"runs_per_s", samples / wall}};
    fmt::print("montecarlo: {} samples on {} thread(s): {:.2f} s, {:.1f} runs/s\n", samples,
               threads, wall, samples / wall);
    if (threads == cores) break;
  }
  report["montecarlo"] = mc;
  {
    const double rate = mc[std::to_string(cores) + "_threads"]["runs_per_s"].get<double>();
    const bool met = cores >= 2 && rate >= kMonteCarloTarget;
    fmt::print("target: Monte-Carlo >= {:.0f} runs/s on 2 threads: {} ({:.1f} runs/s on {})\n",
               kMonteCarloTarget, verdict(met), rate, cores);
    report["targets"]["montecarlo"] = {{"target_runs_per_s", kMonteCarloTarget},
                                       {"runs_per_s", rate},
                                       {"threads", cores},
                                       {"met", met_json(met)}};
  }

  std::vector<std::string> tune = {"tune", (tmp / "paper.toml").string(), "--params", "theta_h,k_h",
                                   "--out", (tmp / "tune").string(), "--quiet"};
  const std::string tune_evals = opts.smoke ? "3" : "20";
  if (quick) tune.insert(tune.end(), {"--max-evals", tune_evals});
  const double tune_wall = TimeChild(tune);
  fmt::print("tune theta_h, k_h ({}): {:.1f} s\n",
             quick ? tune_evals + " evaluations" : std::string("default budget"), tune_wall);
  report["tune"] = {{"wall_time_s", tune_wall}, {"quick", quick}};
  // The robust tuning of the target (issue 16), the same command in --quick too: over the 32
  // samples of the study above (--robust needs distributions to draw from).
  const double robust_wall =
      TimeChild({"tune", (tmp / "paper.toml").string(), "--params", "theta_h,k_h", "--study",
                 (tmp / "robust.study.toml").string(), "--robust", std::to_string(robust_samples),
                 "--quantile", "0.9", "--max-evals", opts.smoke ? "3" : "60", "--out",
                 (tmp / "robust").string(), "--quiet"});
  const bool robust_met = robust_wall <= kRobustTuneTarget;
  fmt::print("tune theta_h, k_h --study (the study above) --robust {} --quantile 0.9 "
             "--max-evals {}: {:.1f} s\n",
             robust_samples, opts.smoke ? 3 : 60, robust_wall);
  fmt::print("target: that robust tuning <= {:.0f} s: {}\n", kRobustTuneTarget,
             verdict(robust_met));
  report["targets"]["robust_tune"] = {{"target_s", kRobustTuneTarget},
                                      {"wall_time_s", robust_wall},
                                      {"met", met_json(robust_met)}};

  TimeChild({"simulate", (tmp / "paper.toml").string(), "--out", (tmp / "log").string(),
             "--observe", "100", "--noise-position", "0.001", "--noise-angle-deg", "0.5", "--seed",
             "3", "--quiet"});
  std::vector<std::string> estimate = {"estimate", (tmp / "log" / "observations.csv").string(),
                                       "--out", (tmp / "estimate").string(), "--quiet"};
  if (opts.smoke) estimate.insert(estimate.end(), {"--starts", "1", "--no-profile"});
  const double est_wall = TimeChild(estimate);
  fmt::print("estimate from a noisy 100 Hz log: {:.2f} s\n", est_wall);
  report["estimate"] = {{"wall_time_s", est_wall}};

  if (out.has_parent_path()) fs::create_directories(out.parent_path());
  common::WriteFileAtomically(out, report.dump(2) + "\n");
  fmt::print("figures written to {}\n", out.string());
}

}  // namespace

void RegisterBench(CLI::App& app) {
  CLI::App* cmd =
      app.add_subcommand("bench", "Measure simulation, Monte-Carlo, tuning and estimation speed");
  auto opts = std::make_shared<BenchOptions>();
  cmd->add_flag("--quick", opts->quick,
                "One repetition and small budgets (about five minutes: the robust tuning of "
                "the target is the same command as without it)");
  cmd->add_flag("--smoke", opts->smoke,
                "Every figure's command at the smallest budgets (seconds): proves the bench "
                "runs; its times are not measurements");
  cmd->add_option("--repeat", opts->repeat, "Repetitions of each simulation")
      ->capture_default_str();
  cmd->add_option("--out", opts->out, "JSON file of the figures")->capture_default_str();
  cmd->add_flag("--force", opts->force, "Replace --out if it exists");
  cmd->add_flag("--coverage", opts->coverage,
                "Instead: how often recap estimate's 95 % intervals contain the truth, over "
                "noise seeds on three scenes (docs/estimation.md; CPU-heavy)");
  cmd->add_option("--seeds", opts->seeds, "--coverage: noise seeds per scene")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--starts", opts->starts, "--coverage: recap estimate --starts")
      ->check(CLI::Range(1, 5))
      ->capture_default_str();
  cmd->add_option("--threads", opts->threads, "--coverage: fits in parallel (0: all cores)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  cmd->callback([opts] { RunBench(*opts); });
}
RECAP_COMMAND(60, RegisterBench);

}  // namespace recap::cli
