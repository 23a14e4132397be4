// `recap bench [--quick] [--repeat N] [--out FILE]`: end-to-end figures on this machine.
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
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "commands.h"
#include "recap/planner/output.h"
#include "recap/planner/scenario.h"
#include "recap/planner/scenario_io.h"
#include "recap/planner/simulator.h"

extern char** environ;

namespace recap::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchOptions {
  bool quick = false;
  int repeat = 5;
  std::string out = "results/bench.json";
  bool force = false;
};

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

void RunBench(const BenchOptions& opts) {
  if (opts.repeat < 1) throw UsageError("--repeat must be at least 1");
  const int repeat = opts.quick ? 1 : opts.repeat;
  const fs::path out(opts.out);
  if (fs::exists(out) && !opts.force) {
    throw UsageError("'" + out.string() + "' exists: choose another --out or pass --force");
  }
  nlohmann::json report;
  report["machine"] = {{"cores", std::thread::hardware_concurrency()}};
  report["quick"] = opts.quick;
  report["repetitions"] = repeat;

  // 1. paper-simulation with each integrator.
  const planner::Scenario base = planner::PaperSimulationScenario();
  std::vector<SimulationFigure> sims;
  sims.push_back(TimeSimulation(base, repeat, "cvode"));
  const double t_ref = sims.front().result.capture_time;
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
  fmt::print("{:<12} {:>9} {:>11} {:>9} {:>9} {:>9} {:>12} {:>9}\n", "integrator", "step", "t_c [s]",
             "wall ms", "min ms", "max ms", "rhs evals", "steps");
  for (const auto& f : sims) {
    fmt::print("{:<12} {:>9} {:>11.6f} {:>9.1f} {:>9.1f} {:>9.1f} {:>12} {:>9}\n", f.integrator,
               f.rk4_step > 0 ? fmt::format("{:g}", f.rk4_step) : "adaptive",
               f.result.capture_time, 1e3 * f.wall.median, 1e3 * f.wall.min, 1e3 * f.wall.max,
               f.result.stats.rhs_evaluations, f.result.stats.steps);
    report["simulation"].push_back({{"integrator", f.integrator},
                                    {"rk4_step_s", f.rk4_step},
                                    {"capture_time_s", f.result.capture_time},
                                    {"wall", ToJson(f.wall)},
                                    {"rhs_evaluations", f.result.stats.rhs_evaluations},
                                    {"steps", f.result.stats.steps},
                                    {"jacobian_evaluations", f.result.stats.jacobian_evaluations}});
  }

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
  planner::WriteFileAtomically(tmp / "paper.toml",
                               planner::ScenarioDocument::FromScenario(base).ToToml());
  const int samples = opts.quick ? 20 : 200;
  planner::WriteFileAtomically(
      tmp / "study.toml",
      fmt::format("[study]\nscenario = \"paper.toml\"\nsamples = {}\nseed = 7\n\n[distributions]\n"
                  "\"target.mass\" = {{ dist = \"normal\", mean = 50.0, sd = 5.0 }}\n"
                  "\"target.spin_deg_s\" = {{ dist = \"uniform\", min = 8.0, max = 12.0 }}\n"
                  "\"contact.friction\" = {{ dist = \"uniform\", min = 0.08, max = 0.12 }}\n",
                  samples));
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  nlohmann::json mc;
  for (unsigned threads : {1u, cores}) {
    const double wall = TimeChild({"montecarlo", (tmp / "study.toml").string(), "--out",
                                   (tmp / ("mc" + std::to_string(threads))).string(), "--threads",
                                   std::to_string(threads), "--quiet"});
    mc[std::to_string(threads) + "_threads"] = {{"wall_s", wall}, {"runs_per_s", samples / wall}};
    fmt::print("montecarlo: {} samples on {} thread(s): {:.2f} s, {:.1f} runs/s\n", samples,
               threads, wall, samples / wall);
    if (threads == cores) break;
  }
  report["montecarlo"] = mc;

  std::vector<std::string> tune = {"tune", (tmp / "paper.toml").string(), "--params", "theta_h,k_h",
                                   "--out", (tmp / "tune").string(), "--quiet"};
  if (opts.quick) tune.insert(tune.end(), {"--max-evals", "20"});
  const double tune_wall = TimeChild(tune);
  fmt::print("tune theta_h, k_h ({}): {:.1f} s\n", opts.quick ? "20 evaluations" : "default budget",
             tune_wall);
  report["tune"] = {{"wall_s", tune_wall}, {"quick", opts.quick}};

  TimeChild({"simulate", (tmp / "paper.toml").string(), "--out", (tmp / "log").string(),
             "--observe", "100", "--noise-position", "0.001", "--noise-angle-deg", "0.5", "--seed",
             "3", "--quiet"});
  const double est_wall = TimeChild({"estimate", (tmp / "log" / "observations.csv").string(),
                                     "--out", (tmp / "estimate").string(), "--quiet"});
  fmt::print("estimate from a noisy 100 Hz log: {:.2f} s\n", est_wall);
  report["estimate"] = {{"wall_s", est_wall}};

  if (out.has_parent_path()) fs::create_directories(out.parent_path());
  planner::WriteFileAtomically(out, report.dump(2) + "\n");
  fmt::print("figures written to {}\n", out.string());
}

}  // namespace

void RegisterBench(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("bench", "Measure simulation, Monte-Carlo, tuning and estimation speed");
  auto opts = std::make_shared<BenchOptions>();
  cmd->add_flag("--quick", opts->quick, "One repetition and small budgets (about a minute)");
  cmd->add_option("--repeat", opts->repeat, "Repetitions of each simulation")->capture_default_str();
  cmd->add_option("--out", opts->out, "JSON file of the figures")->capture_default_str();
  cmd->add_flag("--force", opts->force, "Replace --out if it exists");
  cmd->callback([opts] { RunBench(*opts); });
}
RECAP_COMMAND(60, RegisterBench);

}  // namespace recap::cli
