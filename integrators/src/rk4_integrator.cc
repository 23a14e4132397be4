#include "rk4_integrator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace recap::integrators {

using internal::CallRhs;
using internal::Failure;

namespace {

constexpr int kMaxRootIterations = 200;

std::span<const double> Span(const Eigen::VectorXd& v) {
  return {v.data(), static_cast<std::size_t>(v.size())};
}
std::span<double> Span(Eigen::VectorXd& v) {
  return {v.data(), static_cast<std::size_t>(v.size())};
}

}  // namespace

void Rk4Integrator::Initialize(OdeSystem& system, double t0, std::span<const double> x0) {
  internal::CheckSystemAndState(system, x0);
  system_ = &system;
  stats_ = {};
  StartSegment(t0, x0);
}

void Rk4Integrator::Restart(double t, std::span<const double> x) {
  if (system_ == nullptr) throw std::logic_error("Integrator::Restart called before Initialize");
  internal::CheckSystemAndState(*system_, x);
  ++stats_.restarts;
  StartSegment(t, x);
}

void Rk4Integrator::StartSegment(double t, std::span<const double> x) {
  const int n = static_cast<int>(x.size());
  // x may be State() (that is x_): copy it out before x_ is touched.
  xa_ = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
  num_events_ = system_->NumEvents();
  directions_.resize(num_events_);
  for (int i = 0; i < num_events_; ++i) directions_[i] = system_->Direction(i);
  for (Eigen::VectorXd* v : {&fa_, &fb_, &k2_, &k3_, &k4_, &stage_, &x_end_, &x_b_, &x_c_}) {
    v->setZero(n);
  }
  for (Eigen::VectorXd* v : {&g_, &g_end_, &g_b_, &g_c_}) v->setZero(num_events_);
  x_ = xa_;
  xb_ = xa_;
  ta_ = tb_ = t_ = t;
  fb_valid_ = false;
  observe_steps_ = system_->WantsSteps();
  x_observed_.setZero(n);
  start_pending_ = true;
}

bool Rk4Integrator::EvaluateEvents(double t, const Eigen::VectorXd& x, Eigen::VectorXd& g) {
  ++stats_.event_evaluations;
  return internal::CallEvents(*system_, t, Span(x), Span(g), errors_) == 0;
}

bool Rk4Integrator::Crossed(int i, const Eigen::VectorXd& g_lo, const Eigen::VectorXd& g_hi) const {
  const double lo = g_lo[i];
  const double hi = g_hi[i];
  const bool rising = lo < 0.0 && hi >= 0.0;
  const bool falling = lo > 0.0 && hi <= 0.0;
  switch (directions_[i]) {
    case EventDirection::kRising:
      return rising;
    case EventDirection::kFalling:
      return falling;
    case EventDirection::kBoth:
      break;
  }
  return rising || falling;
}

void Rk4Integrator::Interpolate(double t, Eigen::VectorXd& x) const {
  const double h = tb_ - ta_;
  if (!(h > 0.0)) {
    x = xb_;
    return;
  }
  // Cubic Hermite basis on s = (t - ta) / h; s = 1 gives xb_ exactly.
  const double s = (t - ta_) / h;
  const double r = 1.0 - s;
  const double h00 = (1.0 + 2.0 * s) * r * r;
  const double h10 = s * r * r;
  const double h01 = s * s * (3.0 - 2.0 * s);
  const double h11 = -s * s * r;
  x = h00 * xa_ + (h10 * h) * fa_ + h01 * xb_ + (h11 * h) * fb_;
}

void Rk4Integrator::Observe(double t0, double t1) {
  if (!observe_steps_ || !(t1 > t0)) return;
  // The cubic Hermite interpolant of the current step [ta_, tb_], which holds [t0, t1].
  class Hermite final : public DenseOutput {
   public:
    explicit Hermite(const Rk4Integrator& rk4) : rk4_(rk4) {}
    void Evaluate(double t, std::span<double> x) const override {
      rk4_.Interpolate(t, rk4_.x_observed_);
      std::copy(rk4_.x_observed_.data(), rk4_.x_observed_.data() + rk4_.x_observed_.size(),
                x.data());
    }

   private:
    const Rk4Integrator& rk4_;
  };
  system_->ObserveSteps(t0, t1, Hermite(*this));
}

int Rk4Integrator::RkStep(double t, double t_next) {
  const double h = t_next - t;
  const double t_mid = t + 0.5 * h;
  auto rhs = [this](double tt, const Eigen::VectorXd& x, Eigen::VectorXd& xdot) {
    ++stats_.rhs_evaluations;
    return CallRhs(*system_, tt, Span(x), Span(xdot), errors_);
  };
  stage_ = xa_ + (0.5 * h) * fa_;
  if (int code = rhs(t_mid, stage_, k2_)) return code;
  stage_ = xa_ + (0.5 * h) * k2_;
  if (int code = rhs(t_mid, stage_, k3_)) return code;
  stage_ = xa_ + h * k3_;
  if (int code = rhs(t_next, stage_, k4_)) return code;
  xb_ = xa_ + (h / 6.0) * (fa_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
  // f at the step end: the Hermite interpolant needs it, and it is k1 of the next step.
  return rhs(t_next, xb_, fb_);
}

std::string Rk4Integrator::TakeStep(double t_stop) {
  char text[200];
  if (!fb_valid_) {  // first step of a segment: f at its start
    ++stats_.rhs_evaluations;
    const int code = CallRhs(*system_, tb_, Span(xb_), Span(fb_), errors_);
    if (code < 0) return errors_.Text();
    if (code > 0) {
      std::snprintf(text, sizeof(text),
                    "OdeSystem::Rhs rejected the state at the start t = %.17g (returned %d); a "
                    "smaller step cannot help",
                    tb_, code);
      return text;
    }
    fb_valid_ = true;
  }
  // The new step starts where the last one ended.
  ta_ = tb_;
  xa_.swap(xb_);
  fa_.swap(fb_);

  double h = options_.rk4_step;
  // Land exactly on t_stop; the tolerance avoids a sliver step after rounding.
  bool lands_on_stop = t_stop - ta_ <= h * (1.0 + 1e-9);
  if (lands_on_stop) h = t_stop - ta_;
  for (int halvings = 0;; ++halvings) {
    const double t_next = lands_on_stop ? t_stop : ta_ + h;
    const int code = RkStep(ta_, t_next);
    if (code == 0) {
      tb_ = t_next;
      break;
    }
    if (code < 0 || halvings == kMaxStepHalvings) {
      tb_ = ta_;  // keep a consistent (empty) step at the last good point
      xb_ = xa_;
      fb_ = fa_;
      if (code < 0) return errors_.Text();
      std::snprintf(text, sizeof(text),
                    "OdeSystem::Rhs kept failing recoverably after %d step halvings at t = %.17g",
                    kMaxStepHalvings, ta_);
      return text;
    }
    h *= 0.5;  // recoverable: retry a smaller step
    lands_on_stop = false;
  }
  ++stats_.steps;
  if (std::string error = internal::CheckFinite(Span(xb_), tb_); !error.empty()) {
    tb_ = ta_;
    xb_ = xa_;
    fb_ = fa_;
    return "non-finite state: " + error;
  }
  return "";
}

std::string Rk4Integrator::LocateRoot(int i, double a, double& b) {
  // Invariant: g_i(a) has the sign of g_[i] (strictly), g_i(b) has crossed (g_b_).
  double ga = g_[i];
  double gb = g_b_[i];
  const double scale = std::max({std::abs(a), std::abs(b), 1.0});
  const double tol =
      std::max(options_.event_tolerance, 8.0 * std::numeric_limits<double>::epsilon() * scale);
  // Keeps c off the ends so the bracket closes below tol once the secant has converged.
  const double margin = 0.25 * tol;
  double width_at_check = b - a;
  int side = 0;
  for (int iter = 0; b - a > tol && iter < kMaxRootIterations; ++iter) {
    double c = b - gb * (b - a) / (gb - ga);  // ga and gb differ: ga != 0 has the old sign
    if (iter % 4 == 3) {  // guaranteed progress should the Illinois weights stall
      if (b - a > 0.5 * width_at_check) c = 0.5 * (a + b);
      width_at_check = b - a;
    }
    c = std::clamp(c, a + margin, b - margin);
    Interpolate(c, x_c_);
    if (!EvaluateEvents(c, x_c_, g_c_)) return errors_.Text();
    if (Crossed(i, g_, g_c_)) {
      b = c;
      gb = g_c_[i];
      x_b_ = x_c_;
      g_b_ = g_c_;
      if (side == 1) ga *= 0.5;  // Illinois: this end moved twice, pull the other one in
      side = 1;
    } else {
      a = c;
      ga = g_c_[i];
      if (side == -1) gb *= 0.5;
      side = -1;
    }
  }
  return "";
}

AdvanceResult Rk4Integrator::Advance(double t_out, double t_stop) {
  if (std::string error = internal::CheckAdvanceArguments(system_ != nullptr, t_, t_out, t_stop);
      !error.empty()) {
    return Failure("RK4: " + error);
  }
  if (t_out == t_) return {};
  errors_.Clear();
  if (start_pending_) {
    if (num_events_ > 0 && !EvaluateEvents(t_, x_, g_)) return Failure("RK4: " + errors_.Text());
    start_pending_ = false;
  }

  long steps_this_call = 0;
  for (;;) {
    if (t_ < tb_) {
      // The part (t_, t_end] of the current step that lies ahead of the reported point.
      const double t_end = std::min(tb_, t_out);
      if (t_end == tb_) {
        x_end_ = xb_;
      } else {
        Interpolate(t_end, x_end_);
      }
      if (num_events_ > 0) {
        if (!EvaluateEvents(t_end, x_end_, g_end_)) return Failure("RK4: " + errors_.Text());
        bool any_crossed = false;
        for (int i = 0; i < num_events_ && !any_crossed; ++i) any_crossed = Crossed(i, g_, g_end_);
        if (any_crossed) {
          double b = t_end;
          x_b_ = x_end_;
          g_b_ = g_end_;
          for (int i = 0; i < num_events_; ++i) {
            // Skipped if g_i crosses only after the earliest root found so far.
            if (!Crossed(i, g_, g_b_)) continue;
            if (std::string error = LocateRoot(i, t_, b); !error.empty()) {
              return Failure("RK4: " + error);
            }
          }
          Observe(t_, b);
          AdvanceResult result;
          result.status = AdvanceStatus::kEvent;
          for (int i = 0; i < num_events_; ++i) {
            if (Crossed(i, g_, g_b_)) {
              result.events.push_back(i);
              result.signs.push_back(g_[i] < 0.0 ? 1 : -1);
            }
          }
          t_ = b;
          x_ = x_b_;
          g_ = g_b_;
          return result;
        }
        g_ = g_end_;
      }
      Observe(t_, t_end);
      t_ = t_end;
      x_ = x_end_;
      if (t_ == t_out) return {};
    }
    // Here t_ == tb_ < t_out.
    if (++steps_this_call > options_.max_steps) {
      char text[200];
      std::snprintf(text, sizeof(text),
                    "RK4: max_steps = %ld steps taken in one Advance call at t = %.17g before "
                    "reaching t_out = %.17g",
                    options_.max_steps, t_, t_out);
      return Failure(text);
    }
    if (std::string error = TakeStep(t_stop); !error.empty()) return Failure("RK4: " + error);
  }
}

}  // namespace recap::integrators
