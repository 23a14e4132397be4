// The fitted model over one window: tip interpolation, the target's response to a contact
// against an analytic solution, and Jet derivatives against central differences.
#include <gtest/gtest.h>

#include <ceres/ceres.h>

#include <cmath>

#include "paper_logs.h"
#include "recap/estimation/estimator.h"
#include "recap/estimation/window_model.h"

namespace recap::estimation {
namespace {

ObservationLog EmptyLog(int n, double dt) {
  ObservationLog log;
  for (int i = 0; i < n; ++i) {
    ObservationSample s;
    s.t = i * dt;
    s.arms[1].tip = {10.0, 0.0};  // far away: never touches
    log.samples.push_back(s);
  }
  log.meta.target_radius = 0.35;
  log.meta.tip_radius = {0.1, 0.1};
  return log;
}

TEST(TipTrack, ReproducesQuadraticMotionAndItsVelocityBetweenUnevenSamples) {
  // Hermite interpolation with three-point slopes is exact for quadratics, also on a
  // non-uniform grid (the slopes are the parabola's derivatives).
  ObservationLog log = EmptyLog(12, 0.01);
  for (size_t i = 0; i < log.samples.size(); ++i) log.samples[i].t += (i % 3) * 0.002;
  auto x = [](double t) { return 0.3 - 0.05 * t + 0.7 * t * t; };
  auto a = [](double t) { return 1.0 + 0.2 * t - 0.4 * t * t; };
  for (auto& s : log.samples) {
    s.arms[0].tip = {x(s.t), 2 * x(s.t)};
    s.arms[0].angle = a(s.t);
  }
  const TipTrack track(log, 0);
  for (double t = 0.013; t < 0.1; t += 0.0071) {
    const TipState s = track.At(t);
    EXPECT_NEAR(s.position.x(), x(t), 1e-14);
    EXPECT_NEAR(s.position.y(), 2 * x(t), 1e-14);
    EXPECT_NEAR(s.velocity.x(), -0.05 + 1.4 * t, 1e-12);
    EXPECT_NEAR(s.angle, a(t), 1e-14);
    EXPECT_NEAR(s.rate, 0.2 - 0.8 * t, 1e-12);
  }
}

TEST(WindowModel, HeadOnImpactOnAFixedTipFollowsTheDampedOscillator) {
  // Tip 1 fixed at the origin; the target comes in along -x at v0 without spin. While the
  // spring-damper pushes, m x'' = -(K delta + C delta_dot): delta(t) = v0/wd e^(-zeta wn t)
  // sin(wd t) from the onset at t_on. Compare up to maximum compression.
  const double m = 50, k = 900, c = 6, v0 = 0.05, t_on = 0.105;
  const double wn = std::sqrt(k / m), zeta = c / (2 * std::sqrt(k * m)),
               wd = wn * std::sqrt(1 - zeta * zeta);
  const double t_peak = t_on + std::atan(wd / (zeta * wn)) / wd;
  ObservationLog log = EmptyLog(static_cast<int>(std::floor(t_peak / 0.01)) + 1, 0.01);
  auto delta = [&](double t) {
    return t < t_on ? -v0 * (t_on - t)
                    : v0 / wd * std::exp(-zeta * wn * (t - t_on)) * std::sin(wd * (t - t_on));
  };
  for (auto& s : log.samples) s.target = {0.45 - delta(s.t), 0.0, 0.0};
  const std::array<TipTrack, kArms> tracks{TipTrack(log, 0), TipTrack(log, 1)};
  const WindowData w = MakeWindowData(log, tracks, 0, static_cast<int>(log.samples.size()) - 1,
                                      2e-3);
  WindowConstants wc;
  wc.target_radius = 0.35;
  wc.tip_radius = {0.1, 0.1};
  wc.sigma_position = 1.0;  // residuals in metres
  wc.sigma_angle = 1.0;
  const WindowResidual residual{&w, wc};
  const double state[6] = {0.45 + v0 * t_on, 0, 0, -v0, 0, 0};
  const double lm = std::log(m), li = std::log(3.0), mu = 0.1, lk = std::log(k),
               lc = std::log(c);
  std::vector<double> r(residual.NumResiduals());
  residual(state, &lm, &li, &mu, &lk, &lc, r.data());
  const double peak = delta(t_peak);
  ASSERT_GT(peak, 0.01);
  for (size_t j = 0; j < w.times.size(); ++j) {
    EXPECT_LT(std::abs(r[3 * j]), 2e-3 * peak) << "t = " << w.times[j];
    EXPECT_EQ(r[3 * j + 1], 0.0);
  }
}

// The residual jumps where a parameter change moves a contact onset across an RK4 stage
// (the damping force starts at C delta_dot, MODEL.md 4); the first four windows of the paper
// log have no stage that close to an onset, so central differences of step 1e-6 see a smooth
// function there (windows 4 and 5 do have one: their x0 entry jumps by ~50 sigma / 2h).
class JetDerivatives : public ::testing::TestWithParam<int> {};

TEST_P(JetDerivatives, AgreeWithCentralDifferences) {
  const ObservationLog log = testing::PaperLog();
  const std::array<double, kArms> r_e{0.1, 0.1};
  EstimationOptions short_windows;  // short windows keep rounding and onset jumps small
  short_windows.window_padding = 0.2;
  short_windows.max_window = 2.0;
  const auto spans = FindImpactWindows(log, 0.35, r_e, short_windows, 2e-3);
  ASSERT_GE(spans.size(), 6u);
  const int kWindow = GetParam();
  const std::array<TipTrack, kArms> tracks{TipTrack(log, 0), TipTrack(log, 1)};
  const WindowData w = MakeWindowData(log, tracks, spans[kWindow].first, spans[kWindow].second, 2e-3);
  WindowConstants wc;
  wc.target_radius = 0.35;
  wc.tip_radius = r_e;
  wc.loss = LossKind::kHuber;
  wc.loss_scale = 3.0;
  auto* functor = new WindowResidual{&w, wc};
  const int nr = functor->NumResiduals();
  ceres::AutoDiffCostFunction<WindowResidual, ceres::DYNAMIC, 6, 1, 1, 1, 1, 1> cost(functor, nr);
  // Away from the truth, so that the Huber loss is active on some poses.
  const ObservationSample& s0 = log.samples[spans[kWindow].first];
  const ObservationSample& s1 = log.samples[spans[kWindow].first + 1];
  std::vector<std::vector<double>> x = {
      {s0.target.x(), s0.target.y(), s0.target.z(), (s1.target.x() - s0.target.x()) / 0.01,
       (s1.target.y() - s0.target.y()) / 0.01, (s1.target.z() - s0.target.z()) / 0.01},
      {std::log(45.0)}, {std::log(3.3)}, {0.12}, {std::log(950.0)}, {std::log(5.0)}};
  std::vector<const double*> blocks;
  for (auto& b : x) blocks.push_back(b.data());
  std::vector<std::vector<double>> jac(6);
  std::vector<double*> jac_ptrs;
  for (size_t b = 0; b < 6; ++b) {
    jac[b].resize(nr * x[b].size());
    jac_ptrs.push_back(jac[b].data());
  }
  std::vector<double> r(nr), rp(nr), rm(nr);
  ASSERT_TRUE(cost.Evaluate(blocks.data(), r.data(), jac_ptrs.data()));
  for (size_t b = 0; b < 6; ++b) {
    for (size_t i = 0; i < x[b].size(); ++i) {
      const double saved = x[b][i], h = 1e-6 * std::max(1.0, std::abs(saved));
      x[b][i] = saved + h;
      cost.Evaluate(blocks.data(), rp.data(), nullptr);
      x[b][i] = saved - h;
      cost.Evaluate(blocks.data(), rm.data(), nullptr);
      x[b][i] = saved;
      double norm = 0, err = 0;
      for (int k = 0; k < nr; ++k) {
        const double fd = (rp[k] - rm[k]) / (2 * h), ad = jac[b][k * x[b].size() + i];
        norm = std::max(norm, std::abs(ad));
        err = std::max(err, std::abs(fd - ad));
      }
      ASSERT_GT(norm, 0.0) << "block " << b << " has no effect";
      // Residuals are in sigma units (1 mm): their rounding, ~1e-11, over 2h makes the
      // absolute floor.
      EXPECT_LT(err, 1e-5 * norm + 2e-5) << "block " << b << " entry " << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(PaperWindows, JetDerivatives, ::testing::Values(0, 1, 2, 3));

}  // namespace
}  // namespace recap::estimation
