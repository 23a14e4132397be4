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

// The Jacobian that `cost` returns against central differences of step 1e-6 (relative),
// block by block: max |fd - analytic| < rel_tol * max |analytic| + abs_tol per column, and
// every column has an effect.
void ExpectJacobianMatchesCentralDifferences(const ceres::CostFunction& cost,
                                             std::vector<std::vector<double>> x, double rel_tol,
                                             double abs_tol) {
  const int nr = cost.num_residuals();
  std::vector<const double*> blocks;
  for (auto& b : x) blocks.push_back(b.data());
  std::vector<std::vector<double>> jac(x.size());
  std::vector<double*> jac_ptrs;
  for (size_t b = 0; b < x.size(); ++b) {
    jac[b].resize(nr * x[b].size());
    jac_ptrs.push_back(jac[b].data());
  }
  std::vector<double> r(nr), rp(nr), rm(nr);
  ASSERT_TRUE(cost.Evaluate(blocks.data(), r.data(), jac_ptrs.data()));
  for (size_t b = 0; b < x.size(); ++b) {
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
      EXPECT_LT(err, rel_tol * norm + abs_tol)
          << "block " << b << " entry " << i << " norm " << norm;
    }
  }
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

// A contact onset that moves across an RK4 stage must move the motion continuously: with
// the spec law's damping jump (C delta_dot at onset, MODEL.md 4) the rebound jumps by about
// C v0 (h / 6) / m when the onset crosses a stage, which made cost cliffs in the linked
// fit; the fitted model's damper engages over half a step and removes the jump.
TEST(WindowModel, ContactOnsetAcrossAnRk4StageMovesTheMotionContinuously) {
  const double v0 = 0.05, h = 2e-3, t_stage = 0.104;  // a step boundary
  ObservationLog log = EmptyLog(21, 0.01);
  for (auto& s : log.samples) s.target = {0.45 - v0 * (t_stage - s.t), 0.0, 0.0};
  const std::array<TipTrack, kArms> tracks{TipTrack(log, 0), TipTrack(log, 1)};
  WindowData w = MakeWindowData(log, tracks, 0, 20, h);
  WindowConstants wc;
  wc.target_radius = 0.35;
  wc.tip_radius = {0.1, 0.1};
  wc.sigma_position = 1.0;  // residuals in metres
  wc.sigma_angle = 1.0;
  const double lm = std::log(50.0), li = std::log(3.0), mu = 0.1, lk = std::log(900.0),
               lc = std::log(6.0);
  // The final pose, 0.096 s after the onset, for initial positions putting the onset just
  // before and just after the stage at t_stage.
  auto jump = [&](const WindowData& window) {
    const WindowResidual residual{&window, wc};
    std::vector<double> before(residual.NumResiduals()), after(before.size());
    const double eps = 1e-9;
    const double x_before[6] = {0.45 + v0 * t_stage + eps, 0, 0, -v0, 0, 0};
    const double x_after[6] = {0.45 + v0 * t_stage - eps, 0, 0, -v0, 0, 0};
    residual(x_before, &lm, &li, &mu, &lk, &lc, before.data());
    residual(x_after, &lm, &li, &mu, &lk, &lc, after.data());
    return std::abs(before[before.size() - 3] - after[after.size() - 3]);
  };
  // Continuous: the final position moves by about the 2e-9 of the start.
  EXPECT_LT(jump(w), 1e-8);
  // The spec law in the same integration: the jump this test exists for (~1.5e-7 m).
  w.max_step = 0.0;  // damping_onset_time = max_step / 2 = 0: the law of MODEL.md 4
  EXPECT_GT(jump(w), 5e-8);
}

// With the spec law the damping force jumps to C delta_dot at onset (MODEL.md 4), and the
// residual jumped where a parameter change moved an onset across an RK4 stage (~50 sigma
// over 2h in two of these windows); the fitted model's damper engages over half a step
// (ContactParams::damping_onset_time), so the residual is continuous. What remains are
// kinks, where the clamp f_n = max(0, ...) of a release moves across a stage: windows 4
// and 5 start mid-contact, and a step of 1e-6 straddles one there (a 0.2 % slope mismatch
// that vanishes at 1e-9, where rounding dominates elsewhere). The onset itself is checked
// by WindowModel.ContactOnsetAcrossAnRk4StageMovesTheMotionContinuously.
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
  const WindowData w = MakeWindowData(log, tracks, spans[kWindow].first, spans[kWindow].last, 2e-3);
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
  // Residuals are in sigma units (1 mm): their rounding, ~1e-11, over 2h makes the
  // absolute floor.
  ExpectJacobianMatchesCentralDifferences(cost, x, 1e-5, 2e-5);
}

INSTANTIATE_TEST_SUITE_P(PaperWindows, JetDerivatives, ::testing::Values(0, 1, 2, 3));

// The default windows tile the log: every pose in exactly one window, in order, each window
// linked to the next (one trajectory); with finite padding, only the free flight within the
// padding of an impact is kept, and windows separated by a gap are not linked.
TEST(ImpactWindows, TileTheLogIntoOneLinkedTrajectoryOrPaddedSpans) {
  const ObservationLog log = testing::PaperLog();
  const std::array<double, kArms> r_e{0.1, 0.1};
  const auto all = FindImpactWindows(log, 0.35, r_e, EstimationOptions{}, 2e-3);
  ASSERT_GE(all.size(), 10u);
  EXPECT_EQ(all.front().first, 0);
  EXPECT_EQ(all.back().last, static_cast<int>(log.samples.size()) - 1);
  for (size_t w = 0; w < all.size(); ++w) {
    EXPECT_LE(log.samples[all[w].last].t - log.samples[all[w].first].t, 3.0 + 1e-9) << w;
    EXPECT_GE(all[w].last - all[w].first + 1, 8) << w;
    if (w + 1 < all.size()) {
      EXPECT_EQ(all[w + 1].first, all[w].last + 1) << w;
      EXPECT_TRUE(all[w].linked) << w;
    }
  }
  EXPECT_FALSE(all.back().linked);

  // Independent windows: the same cuts, no link.
  EstimationOptions independent;
  independent.link_windows = false;
  const auto alone = FindImpactWindows(log, 0.35, r_e, independent, 2e-3);
  ASSERT_EQ(alone.size(), all.size());
  for (size_t w = 0; w < all.size(); ++w) {
    EXPECT_EQ(alone[w].first, all[w].first) << w;
    EXPECT_EQ(alone[w].last, all[w].last) << w;
    EXPECT_FALSE(alone[w].linked) << w;
  }

  EstimationOptions padded;
  padded.window_padding = 0.5;
  const auto some = FindImpactWindows(log, 0.35, r_e, padded, 2e-3);
  int fitted = 0, trajectories = 0;
  for (size_t w = 0; w < some.size(); ++w) {
    fitted += some[w].last - some[w].first + 1;
    trajectories += some[w].linked ? 0 : 1;
    if (some[w].linked) {
      ASSERT_LT(w + 1, some.size());
      EXPECT_EQ(some[w + 1].first, some[w].last + 1) << w;
    } else if (w + 1 < some.size()) {
      EXPECT_GT(some[w + 1].first, some[w].last + 1) << w;  // a gap: not fitted
    }
  }
  // The impacts of t < 21 s are separated by free flights longer than 1 s.
  EXPECT_GE(trajectories, 5);
  EXPECT_LT(fitted, static_cast<int>(log.samples.size()) * 2 / 3);
}

// A linked window's cost: the continuity defect is the window's end state (integrated on to
// the next window's first sample) minus the next state, over the tolerance; its Jacobian,
// analytic in the next state and Jets in the rest, against central differences.
TEST(LinkedWindowCost, DefectAndJacobianAgreeWithTheIntegrationAndCentralDifferences) {
  const ObservationLog log = testing::PaperLog();
  const std::array<double, kArms> r_e{0.1, 0.1};
  const auto spans = FindImpactWindows(log, 0.35, r_e, EstimationOptions{}, 2e-3);
  const WindowSpan span = spans[0];  // 0 to about 2 s, through the first impact
  ASSERT_TRUE(span.linked);
  const std::array<TipTrack, kArms> tracks{TipTrack(log, 0), TipTrack(log, 1)};
  const WindowData w = MakeWindowData(log, tracks, span.first, span.last, 5e-3, span.last + 1);
  const WindowData longer = MakeWindowData(log, tracks, span.first, span.last + 1, 5e-3);
  WindowConstants wc;
  wc.target_radius = 0.35;
  wc.tip_radius = r_e;
  const WindowResidual residual{&w, wc};
  const LinkedWindowCost cost(residual);
  const int nr = residual.NumResiduals();
  ASSERT_EQ(nr, 3 * (span.last - span.first + 1) + 6);
  ASSERT_EQ(cost.num_residuals(), nr);
  // The target at rest, spinning at 10 deg/s, as it starts (MODEL.md 7.1); the tips come.
  // The next state: the log's pose at the next sample, at rest.
  const Eigen::Vector3d pose = log.samples[span.first].target;
  const Eigen::Vector3d next = log.samples[span.last + 1].target;
  std::vector<std::vector<double>> x = {
      {pose.x(), pose.y(), pose.z(), 0.0, 0.0, 10 * testing::kDeg},
      {std::log(48.0)},
      {std::log(3.1)},
      {0.11},
      {std::log(900.0)},
      {std::log(6.0)},
      {next.x(), next.y(), next.z(), 0.0, 0.0, 0.0}};
  std::vector<const double*> blocks;
  for (auto& b : x) blocks.push_back(b.data());
  std::vector<double> r(nr);
  ASSERT_TRUE(cost.Evaluate(blocks.data(), r.data(), nullptr));
  // The defect's pose part equals the pose residual of the longer window's last sample (the
  // same integration, compared there with the log's pose, which is the next state's).
  const WindowResidual plain{&longer, wc};
  std::vector<double> rl(plain.NumResiduals());
  plain(x[0].data(), x[1].data(), x[2].data(), x[3].data(), x[4].data(), x[5].data(), rl.data());
  const int tail = nr - 6;
  EXPECT_NEAR(r[tail] * kContinuityTolerance, rl[rl.size() - 3], 1e-9);
  EXPECT_NEAR(r[tail + 1] * kContinuityTolerance, rl[rl.size() - 2], 1e-9);
  EXPECT_NEAR(r[tail + 2] * kContinuityTolerance, rl[rl.size() - 1], 1e-9);

  // The defect is weighted 1000x, which scales rounding up; a release kink near the start
  // leaves 4e-5 relative in log C. A wrong block would be off by O(1).
  ExpectJacobianMatchesCentralDifferences(cost, x, 1e-4, 1e-3);
}

}  // namespace
}  // namespace recap::estimation
