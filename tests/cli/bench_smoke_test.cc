// `recap bench --smoke`: every command the bench's figures come from runs and reports what
// docs/performance.md says it does (a bench that fails goes unnoticed otherwise: it once
// exited 1 on main for a session). The times are not judged; the physics is: every
// integrator captures the paper's target at the same t_c.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace {

namespace fs = std::filesystem;

TEST(BenchSmoke, EveryFigureRunsAndEveryIntegratorCapturesAtTheSameTime) {
  const fs::path dir =
      fs::temp_directory_path() / ("recap-bench-smoke-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path out = dir / "bench.json";
  const std::string command = std::string(RECAP_EXECUTABLE) + " bench --smoke --out '" +
                              out.string() + "' > '" + (dir / "log.txt").string() + "' 2>&1";
  const int status = std::system(command.c_str());
  std::ifstream log_file(dir / "log.txt");
  const std::string log((std::istreambuf_iterator<char>(log_file)),
                        std::istreambuf_iterator<char>());
  ASSERT_EQ(status, 0) << log;
  std::ifstream in(out);
  const nlohmann::json bench = nlohmann::json::parse(in);
  fs::remove_all(dir);

  EXPECT_TRUE(bench.at("smoke").get<bool>());
  // which build the figures are of (scripts/build-pgo's is faster), in the JSON as in the
  // printed table
  const std::string pgo = bench.at("profile_guided_optimisation").get<std::string>();
  EXPECT_NE(log.find("profile-guided optimisation: " + pgo + "\n"), std::string::npos) << log;
  EXPECT_TRUE(pgo == "off" || pgo.find("RECAP_PGO=") != std::string::npos) << pgo;
  std::set<std::string> integrators;
  const double t_c = bench.at("simulation").at(0).at("capture_time_s").get<double>();
  EXPECT_NEAR(t_c, 45.4, 0.5);  // MODEL.md 7.1
  for (const auto& row : bench.at("simulation")) {
    integrators.insert(row.at("integrator").get<std::string>());
    // recap bench picks the RK4 step whose t_c is within 1e-3 s of CVODE's; the others are
    // adaptive at the default tolerances.
    EXPECT_NEAR(row.at("capture_time_s").get<double>(), t_c, 1e-3) << row.dump();
    EXPECT_GT(row.at("steps").get<long>(), 1000) << row.dump();
    EXPECT_GT(row.at("wall_time").at("median_s").get<double>(), 0.0);
  }
  EXPECT_EQ(integrators, (std::set<std::string>{"cvode", "cvode-dq", "arkode-erk", "rk4"}));
  EXPECT_GT(bench.at("state_derivative").at("unknowns").get<int>(), 0);
  EXPECT_GT(bench.at("state_derivative").at("jacobian_cpu_s").get<double>(), 0.0);
  for (const auto& [threads, figure] : bench.at("montecarlo").items()) {
    EXPECT_GT(figure.at("runs_per_s").get<double>(), 0.0) << threads;
  }
  EXPECT_GT(bench.at("tune").at("wall_time_s").get<double>(), 0.0);
  EXPECT_GT(bench.at("estimate").at("wall_time_s").get<double>(), 0.0);
  // Smoke budgets judge no target, but every target is reported.
  for (const char* target : {"simulation", "montecarlo", "robust_tune"}) {
    EXPECT_TRUE(bench.at("targets").at(target).at("met").is_null()) << target;
  }
}

}  // namespace
