#include "recap/estimation/estimator.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <fmt/core.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <memory>
#include <sstream>

namespace recap::estimation {
namespace {

constexpr std::array<const char*, kNumParameters> kNames{"mass", "inertia", "friction",
                                                         "stiffness", "damping"};
constexpr std::array<const char*, kNumParameters> kUnits{"kg", "kg m^2", "-", "N/m", "N s/m"};

bool IsLogParameter(Parameter p) { return p != Parameter::kFriction; }

double& Ref(PhysicalParams& params, Parameter p) {
  switch (p) {
    case Parameter::kMass:
      return params.mass;
    case Parameter::kInertia:
      return params.inertia;
    case Parameter::kFriction:
      return params.friction;
    case Parameter::kStiffness:
      return params.stiffness;
    case Parameter::kDamping:
      return params.damping;
  }
  return params.mass;
}

std::string JoinNames(const std::vector<Parameter>& ps) {
  std::string s;
  for (size_t i = 0; i < ps.size(); ++i) {
    if (i > 0) s += i + 1 == ps.size() ? " and " : ", ";
    s += ParameterName(ps[i]);
  }
  return s;
}

// Gap r_t + r_e - |p_t - p_e| of the closer arm at sample i, from the observations alone.
double ObservedGap(const ObservationSample& s, double r_t, const std::array<double, kArms>& r_e) {
  double gap = -INFINITY;
  for (int k = 0; k < kArms; ++k) {
    gap = std::max(gap, r_t + r_e[k] - (s.target.head<2>() - s.arms[k].tip).norm());
  }
  return gap;
}

// Runs [first, last] of samples whose observed gap exceeds -margin and that reach contact
// (gap > 0 somewhere): the impacts as the log shows them.
std::vector<std::pair<int, int>> ContactRuns(const ObservationLog& log, double r_t,
                                             const std::array<double, kArms>& r_e,
                                             double margin) {
  const auto& s = log.samples;
  const int n = static_cast<int>(s.size());
  std::vector<std::pair<int, int>> runs;
  for (int i = 0; i < n;) {
    if (!(ObservedGap(s[i], r_t, r_e) > -margin)) {
      ++i;
      continue;
    }
    int j = i;
    double max_gap = -INFINITY;
    while (j < n && ObservedGap(s[j], r_t, r_e) > -margin) {
      max_gap = std::max(max_gap, ObservedGap(s[j], r_t, r_e));
      ++j;
    }
    if (max_gap > 0.0) runs.emplace_back(i, j - 1);
    i = j;
  }
  return runs;
}

// Line fit x(t) = a + b (t - t0) to the first `count` poses of a window (at least 3): the
// poses before its first near-contact sample, where the target is free; the padding makes
// them many enough to average the motion-capture noise out of the velocity.
std::array<double, 6> GuessState(const WindowData& w, int count) {
  const int size = static_cast<int>(w.times.size());
  const int n = std::clamp(count, std::min(3, size), size);
  std::array<double, 6> x{};
  const double t0 = w.times[0];
  double st = 0, stt = 0;
  Eigen::Vector3d sy = Eigen::Vector3d::Zero(), sty = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const double t = w.times[i] - t0;
    st += t;
    stt += t * t;
    sy += w.observed[i];
    sty += t * w.observed[i];
  }
  const double det = n * stt - st * st;
  for (int c = 0; c < 3; ++c) {
    const double slope = det > 0 ? (n * sty(c) - st * sy(c)) / det : 0.0;
    x[c] = (sy(c) - slope * st) / n;
    x[3 + c] = slope;
  }
  return x;
}

// Poses first..last of the log, for a line fit.
WindowData PosesOf(const ObservationLog& log, int first, int last) {
  WindowData w;
  w.first = first;
  w.last = last;
  for (int i = first; i <= last; ++i) {
    w.times.push_back(log.samples[i].t);
    w.observed.push_back(log.samples[i].target);
  }
  return w;
}

// Starting mass from the impulse-momentum balance m (v_after - v_before) = sum F dt over the
// impacts with at least 10 free poses on both sides (up to 1 s, up to the neighbouring
// impact), with F = K delta n from the observed gap (damping and friction left out: a start
// within tens of percent is all Levenberg-Marquardt needs, while a start far off, such as a
// fixed 10 kg, can end in a local minimum where a light target rides on the tip).
double GuessMass(const ObservationLog& log, const WindowConstants& c, double stiffness,
                 double margin) {
  const auto runs = ContactRuns(log, c.target_radius, c.tip_radius, margin);
  const auto& s = log.samples;
  const int n = static_cast<int>(s.size());
  double num = 0.0, den = 0.0;
  for (size_t r = 0; r < runs.size(); ++r) {
    const auto [first, last] = runs[r];
    int begin = r > 0 ? runs[r - 1].second + 1 : 0;
    while (begin < first && s[begin].t < s[first].t - 1.0) ++begin;
    int end = r + 1 < runs.size() ? runs[r + 1].first - 1 : n - 1;
    while (end > last && s[end].t > s[last].t + 1.0) --end;
    const int free_before = first - begin, free_after = end - last;
    if (free_before < 10 || free_after < 10) continue;
    const std::array<double, 6> before = GuessState(PosesOf(log, begin, first - 1), free_before);
    const std::array<double, 6> after = GuessState(PosesOf(log, last + 1, end), free_after);
    // Velocities at the run's start and end: the fits are about each segment's first pose.
    const Eigen::Vector2d dv(after[3] - before[3], after[4] - before[4]);
    Eigen::Vector2d impulse = Eigen::Vector2d::Zero();
    for (int i = first; i <= last + 1; ++i) {
      const double dt = s[i].t - s[i - 1].t;
      for (int k = 0; k < kArms; ++k) {
        const Eigen::Vector2d d = s[i].target.head<2>() - s[i].arms[k].tip;
        const double delta = c.target_radius + c.tip_radius[k] - d.norm();
        if (delta > 0.0) impulse += stiffness * delta * dt * d.normalized();
      }
    }
    num += impulse.dot(dv);
    den += dv.squaredNorm();
  }
  return num > 0.0 && den > 0.0 ? num / den : NAN;
}

// x + diag(scale) delta: a block's tangent space in scaled coordinates (for the covariance).
class ScaledManifold : public ceres::Manifold {
 public:
  explicit ScaledManifold(const Eigen::VectorXd& scale) : scale_(scale) {}
  int AmbientSize() const override { return static_cast<int>(scale_.size()); }
  int TangentSize() const override { return static_cast<int>(scale_.size()); }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    for (int i = 0; i < scale_.size(); ++i) x_plus_delta[i] = x[i] + scale_(i) * delta[i];
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::MatrixXd>(jacobian, scale_.size(), scale_.size()) = scale_.asDiagonal();
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    for (int i = 0; i < scale_.size(); ++i) y_minus_x[i] = (y[i] - x[i]) / scale_(i);
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::MatrixXd>(jacobian, scale_.size(), scale_.size()) =
        scale_.cwiseInverse().asDiagonal();
    return true;
  }

 private:
  Eigen::VectorXd scale_;
};

// The log with each target pose coordinate replaced by the median of the 5 samples around
// it: for the starting guesses and the impact windows only, so that a gross motion-capture
// outlier (a swapped marker) can neither fake a contact nor spoil a line fit or the
// impulse-momentum mass guess. The fit itself sees the raw poses through the robust loss.
ObservationLog MedianFiltered(const ObservationLog& log) {
  ObservationLog out = log;
  const int n = static_cast<int>(log.samples.size());
  for (int i = 0; i < n; ++i) {
    const int a = std::max(0, std::min(i - 2, n - 5)), b = std::min(n, a + 5);
    for (int c = 0; c < 3; ++c) {
      std::array<double, 5> v{};
      int m = 0;
      for (int j = a; j < b; ++j) v[m++] = log.samples[j].target(c);
      std::nth_element(v.begin(), v.begin() + m / 2, v.begin() + m);
      out.samples[i].target(c) = v[m / 2];
    }
  }
  return out;
}

// One fit's unknowns (the Ceres problem's parameter blocks point into them) and where its
// last solve stopped.
// The windows of one tiling of the log (one max_window): spans, model data, guessed states.
struct Tiling {
  double max_window = 0.0;
  std::vector<WindowSpan> spans;
  std::vector<WindowData> windows;
  std::vector<std::array<double, 6>> guessed_states;
  std::vector<ImpactWindow> info;
  bool linked = false;
};

struct SystematicResidual {
  double from = 0.0, to = 0.0, z = 0.0;
};

struct Fit {
  const Tiling* tiling = nullptr;
  std::array<double, kNumParameters> theta{};
  std::vector<std::array<double, 6>> states;
  ceres::Solver::Summary summary;
  int iterations = 0;
  double initial_cost = NAN;
  bool converged = false;
};

// body(0..n-1) on up to `threads` threads; each index is independent, so the results do not
// depend on the thread count. The first exception is rethrown.
void ParallelFor(int n, int threads, const std::function<void(int)>& body) {
  if (n <= 0) return;
  threads = std::clamp(threads, 1, n);
  std::atomic<int> next{0};
  std::mutex mutex;
  std::exception_ptr error;
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      try {
        body(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

const char* OutcomeName(Outcome o) {
  switch (o) {
    case Outcome::kEstimated:
      return "estimated";
    case Outcome::kNotIdentifiable:
      return "not_identifiable";
    case Outcome::kNotConverged:
      return "not_converged";
  }
  return "not_converged";
}

const char* ParameterName(Parameter p) { return kNames[static_cast<int>(p)]; }
const char* ParameterUnit(Parameter p) { return kUnits[static_cast<int>(p)]; }
double Get(const PhysicalParams& params, Parameter p) {
  PhysicalParams copy = params;
  return Ref(copy, p);
}

std::vector<Parameter> ParseParameterList(const std::string& list) {
  std::vector<Parameter> out;
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    int found = -1;
    for (int i = 0; i < kNumParameters; ++i) {
      if (item == kNames[i]) found = i;
    }
    if (found < 0) {
      throw std::invalid_argument(fmt::format(
          "unknown parameter '{}' (allowed: mass, inertia, friction, stiffness, damping)", item));
    }
    const Parameter p = static_cast<Parameter>(found);
    if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
  }
  if (out.empty()) throw std::invalid_argument("the list of parameters to estimate is empty");
  std::sort(out.begin(), out.end());
  return out;
}

LossKind ParseLoss(const std::string& name) {
  if (name == "huber") return LossKind::kHuber;
  if (name == "cauchy") return LossKind::kCauchy;
  if (name == "none") return LossKind::kNone;
  throw std::invalid_argument(
      fmt::format("unknown loss '{}' (allowed: huber, cauchy, none)", name));
}

std::vector<WindowSpan> FindImpactWindows(const ObservationLog& log, double r_t,
                                          const std::array<double, kArms>& r_e,
                                          const EstimationOptions& o, double margin) {
  const auto& s = log.samples;
  const int n = static_cast<int>(s.size());
  const auto runs = ContactRuns(log, r_t, r_e, margin);
  auto first_at_or_after = [&](double t) {
    return static_cast<int>(
        std::lower_bound(s.begin(), s.end(), t, [](const auto& x, double v) { return x.t < v; }) -
        s.begin());
  };
  auto last_at_or_before = [&](double t) {
    return static_cast<int>(
               std::upper_bound(s.begin(), s.end(), t,
                                [](double v, const auto& x) { return v < x.t; }) -
               s.begin()) -
           1;
  };
  std::vector<WindowSpan> windows;
  // Each merged span: the samples [first, last] and the impacts inside it.
  size_t r = 0;
  while (r < runs.size()) {
    const int first = std::max(0, first_at_or_after(s[runs[r].first].t - o.window_padding));
    size_t end_run = r;
    int last = std::min(n - 1, last_at_or_before(s[runs[r].second].t + o.window_padding));
    while (end_run + 1 < runs.size() &&
           s[runs[end_run + 1].first].t - o.window_padding <= s[last].t) {
      ++end_run;
      last = std::min(n - 1, last_at_or_before(s[runs[end_run].second].t + o.window_padding));
    }
    // Cut half-way between consecutive impacts, then split pieces longer than max_window
    // into near-equal ones; all are linked, so the cuts cost no information.
    std::vector<int> cuts{first};
    for (size_t k = r; k < end_run; ++k) cuts.push_back((runs[k].second + runs[k + 1].first) / 2 + 1);
    cuts.push_back(last + 1);
    std::vector<WindowSpan> span;
    for (size_t c = 0; c + 1 < cuts.size(); ++c) {
      const int a = cuts[c], b = cuts[c + 1] - 1;
      if (b < a) continue;
      const double length = s[b].t - s[a].t;
      const int pieces = std::max(1, static_cast<int>(std::ceil(length / o.max_window - 1e-9)));
      const int count = b - a + 1;
      for (int p = 0; p < pieces; ++p) {
        const int f = a + p * count / pieces, l = a + (p + 1) * count / pieces - 1;
        // A piece too short to stand alone joins the one before it.
        if (!span.empty() && l - f + 1 < 8) {
          span.back().last = l;
        } else if (l >= f) {
          span.push_back({f, l, true});
        }
      }
    }
    if (span.size() > 1 && span[0].last - span[0].first + 1 < 8) {
      span[1].first = span[0].first;
      span.erase(span.begin());
    }
    if (!span.empty() && span.front().last - span.front().first + 1 >= 8) {
      span.back().linked = false;
      if (!o.link_windows) {
        for (WindowSpan& piece : span) piece.linked = false;
      }
      windows.insert(windows.end(), span.begin(), span.end());
    }
    r = end_run + 1;
  }
  return windows;
}

namespace {

// Bad options are input errors (std::invalid_argument), named with the value and the range.
void ValidateOptions(const EstimationOptions& o) {
  auto require = [](bool ok, const char* name, double value, const char* allowed) {
    if (!ok) {
      throw std::invalid_argument(
          fmt::format("estimation option {} = {} is out of range: allowed {}", name, value,
                      allowed));
    }
  };
  auto positive_or_unset = [&](double v, const char* name) {
    require(std::isnan(v) || (std::isfinite(v) && v > 0.0), name, v, "> 0 (or unset)");
  };
  auto nonnegative_or_unset = [&](double v, const char* name) {
    require(std::isnan(v) || (std::isfinite(v) && v >= 0.0), name, v, ">= 0 (or unset)");
  };
  require(std::isfinite(o.loss_scale) && o.loss_scale > 0.0, "loss_scale", o.loss_scale, "> 0");
  positive_or_unset(o.sigma_position, "sigma_position");
  positive_or_unset(o.sigma_angle, "sigma_angle");
  positive_or_unset(o.target_radius, "target_radius");
  positive_or_unset(o.tip_radius[0], "tip_radius[0]");
  positive_or_unset(o.tip_radius[1], "tip_radius[1]");
  nonnegative_or_unset(o.window_margin, "window_margin");
  require(o.window_padding > 0.0, "window_padding",
          o.window_padding, "> 0 (infinite: all the free flight)");
  require(o.max_window > 0.0, "max_window", o.max_window, "> 0");
  require(std::isfinite(o.max_step) && o.max_step > 0.0, "max_step", o.max_step, "> 0");
  require(o.max_iterations >= 1, "max_iterations", o.max_iterations, ">= 1");
  for (const PhysicalParams* p : {&o.fixed, &o.initial}) {
    const char* which = p == &o.fixed ? "fixed" : "initial";
    positive_or_unset(p->mass, fmt::format("{}.mass", which).c_str());
    positive_or_unset(p->inertia, fmt::format("{}.inertia", which).c_str());
    nonnegative_or_unset(p->friction, fmt::format("{}.friction", which).c_str());
    positive_or_unset(p->stiffness, fmt::format("{}.stiffness", which).c_str());
    nonnegative_or_unset(p->damping, fmt::format("{}.damping", which).c_str());
    positive_or_unset(p->regularization, fmt::format("{}.regularization", which).c_str());
  }
}

}  // namespace

EstimationResult Estimate(const ObservationLog& log, const EstimationOptions& options) {
  ValidateOptions(options);
  const auto wall_start = std::chrono::steady_clock::now();
  EstimationResult result;
  const ObservationMeta& meta = log.meta;
  const PhysicalParams truth = meta.truth.value_or(PhysicalParams{});

  WindowConstants c;
  c.target_radius = std::isfinite(options.target_radius) ? options.target_radius
                                                         : meta.target_radius;
  for (int k = 0; k < kArms; ++k) {
    c.tip_radius[k] =
        std::isfinite(options.tip_radius[k]) ? options.tip_radius[k] : meta.tip_radius[k];
  }
  if (!(c.target_radius > 0.0) || !(c.tip_radius[0] > 0.0) || !(c.tip_radius[1] > 0.0)) {
    throw std::invalid_argument(
        "the contact geometry is unknown: give the target radius and the tip radius (the "
        "sidecar observations.json or --target-radius and --tip-radius)");
  }
  if (log.samples.size() < 8) throw std::invalid_argument("the log has fewer than 8 samples");
  auto is_estimated = [&](Parameter p) {
    return std::find(options.estimate.begin(), options.estimate.end(), p) !=
           options.estimate.end();
  };
  // Values of the parameters held fixed.
  PhysicalParams held;
  for (int i = 0; i < kNumParameters; ++i) {
    const Parameter p = static_cast<Parameter>(i);
    if (is_estimated(p)) continue;
    double v = Get(options.fixed, p);
    if (!std::isfinite(v)) v = Get(truth, p);
    if (!std::isfinite(v) && (p == Parameter::kStiffness || p == Parameter::kDamping)) {
      throw std::invalid_argument(fmt::format(
          "the contact {} is neither estimated nor known: give --{} or estimate it",
          ParameterName(p), ParameterName(p)));
    }
    Ref(held, p) = v;
  }
  c.regularization = std::isfinite(options.fixed.regularization) ? options.fixed.regularization
                     : std::isfinite(truth.regularization)       ? truth.regularization
                                                                 : 1e-4;
  held.regularization = c.regularization;
  result.held = held;

  // Noise sigmas: given, recorded, or measured by a first fit.
  bool measure_sigmas = false;
  if (std::isfinite(options.sigma_position) && std::isfinite(options.sigma_angle)) {
    c.sigma_position = options.sigma_position;
    c.sigma_angle = options.sigma_angle;
    result.sigma_source = "options";
  } else if (meta.noise_position > 0.0 && meta.noise_angle > 0.0) {
    c.sigma_position = meta.noise_position;
    c.sigma_angle = meta.noise_angle;
    result.sigma_source = "sidecar";
  } else {
    // Provisional weights (1 mm ~ 1 mrad) until the residuals tell.
    c.sigma_position = 1e-3;
    c.sigma_angle = 1e-3;
    measure_sigmas = true;
    result.sigma_source = "residuals";
  }

  const double margin = std::isfinite(options.window_margin)
                            ? options.window_margin
                            : 2e-3 + 3.0 * (measure_sigmas ? 0.0 : c.sigma_position);
  const ObservationLog filtered = MedianFiltered(log);
  const std::array<TipTrack, kArms> tracks{TipTrack(log, 0), TipTrack(log, 1)};
  // The windows for a window length bound: their spans, model data, guessed states.
  auto make_tiling = [&](double max_window) {
    auto t = std::make_unique<Tiling>();
    EstimationOptions o = options;
    o.max_window = max_window;
    t->max_window = max_window;
    t->spans = FindImpactWindows(filtered, c.target_radius, c.tip_radius, o, margin);
    for (const WindowSpan& span : t->spans) {
      t->windows.push_back(MakeWindowData(log, tracks, span.first, span.last, options.max_step,
                                          span.linked ? span.last + 1 : -1));
      ImpactWindow iw;
      iw.start = log.samples[span.first].t;
      iw.end = log.samples[span.last].t;
      iw.samples = span.last - span.first + 1;
      iw.linked = span.linked;
      iw.max_gap = -INFINITY;
      for (int i = span.first; i <= span.last; ++i) {
        iw.max_gap = std::max(iw.max_gap,
                              ObservedGap(filtered.samples[i], c.target_radius, c.tip_radius));
      }
      t->info.push_back(iw);
      t->linked = t->linked || span.linked;
    }
    // Window states: a line fit to the free poses a window starts with, or to its first
    // 0.5 s when it starts in contact or just before one (a split squeeze): from 3 noisy
    // poses the velocity would be off by centimetres per second and the fit would end in a
    // wrong minimum.
    for (const WindowData& w : t->windows) {
      int free_count = 0;
      while (w.first + free_count <= w.last &&
             ObservedGap(filtered.samples[w.first + free_count], c.target_radius,
                         c.tip_radius) <= -margin) {
        ++free_count;
      }
      int count = free_count;
      if (count < 10) {
        count = 0;
        while (w.first + count <= w.last && w.times[count] - w.times[0] < 0.5) ++count;
      }
      t->guessed_states.push_back(GuessState(PosesOf(filtered, w.first, w.last), count));
    }
    return t;
  };
  std::vector<std::unique_ptr<Tiling>> tilings;
  tilings.push_back(make_tiling(options.max_window));
  if (tilings[0]->spans.empty()) {
    throw NotIdentifiable(fmt::format(
        "no impact in the log: the target never touches a tip (observed gap r_t + r_e - "
        "|p_t - p_e| never positive), so {} cannot be identified",
        JoinNames(options.estimate)));
  }

  double deepest = -INFINITY;
  for (const ImpactWindow& iw : tilings[0]->info) deepest = std::max(deepest, iw.max_gap);
  if (!measure_sigmas && deepest < 3.0 * c.sigma_position) {
    result.notes.push_back(fmt::format(
        "the impacts are hardly visible in the poses: the deepest observed penetration, "
        "{:.3g} mm, is below 3 position sigmas ({:.3g} mm), so the starting mass (from the "
        "observed penetrations) and every estimate rest on little information",
        1e3 * deepest, 3e3 * c.sigma_position));
  }

  // Unknowns: log m, log I, mu, log K, log C.
  PhysicalParams start;
  start.stiffness = std::isfinite(options.initial.stiffness) ? options.initial.stiffness
                    : std::isfinite(Get(held, Parameter::kStiffness)) ? held.stiffness
                                                                      : 1000.0;
  start.damping = std::isfinite(options.initial.damping) ? options.initial.damping
                  : std::isfinite(Get(held, Parameter::kDamping)) ? held.damping
                                                                  : 10.0;
  start.mass = std::isfinite(options.initial.mass) ? options.initial.mass : 10.0;
  if (!std::isfinite(options.initial.mass) && is_estimated(Parameter::kMass)) {
    const double guess = GuessMass(filtered, c, start.stiffness, margin);
    if (std::isfinite(guess)) start.mass = guess;
  }
  start.inertia = std::isfinite(options.initial.inertia)
                      ? options.initial.inertia
                      : 0.5 * start.mass * c.target_radius * c.target_radius;
  start.friction = std::isfinite(options.initial.friction) ? options.initial.friction : 0.3;
  result.start = start;
  auto to_theta = [&](const PhysicalParams& from) {
    std::array<double, kNumParameters> th{};
    for (int i = 0; i < kNumParameters; ++i) {
      const Parameter p = static_cast<Parameter>(i);
      const double v = is_estimated(p) ? Get(from, p) : Get(held, p);
      th[i] = IsLogParameter(p) ? std::log(std::max(v, 1e-300)) : v;
    }
    return th;
  };
  auto physical = [&](const std::array<double, kNumParameters>& th) {
    PhysicalParams out;
    for (Parameter p : options.estimate) {
      const int i = static_cast<int>(p);
      Ref(out, p) = IsLogParameter(p) ? std::exp(th[i]) : th[i];
    }
    return out;
  };
  // The designed starts: the default, then a half fraction 2^(3-1) of two levels of mass,
  // inertia (as a fraction of m r_t^2) and friction, over the physical ranges.
  std::vector<PhysicalParams> start_points{start};
  {
    const double r2 = c.target_radius * c.target_radius;
    const double design[4][3] = {{-1, -1, +1}, {+1, -1, -1}, {-1, +1, -1}, {+1, +1, +1}};
    for (int d = 0; d < 4 && static_cast<int>(start_points.size()) < options.starts; ++d) {
      PhysicalParams q = start;
      q.mass = start.mass * (design[d][0] < 0 ? 1.0 / 1.6 : 1.6);
      if (is_estimated(Parameter::kInertia)) {
        q.inertia = (design[d][1] < 0 ? 0.2 : 0.8) *
                    (is_estimated(Parameter::kMass) ? q.mass : Get(held, Parameter::kMass)) * r2;
      }
      q.friction = design[d][2] < 0 ? 0.05 : 0.6;
      if (!is_estimated(Parameter::kMass)) q.mass = start.mass;
      start_points.push_back(q);
    }
  }

  // One residual block per window; linked: with the continuity defect to the next window's
  // state (LinkedWindowCost), else the poses alone.
  auto build = [&](const WindowConstants& wc, bool linked, Fit& f) {
    const auto& windows = f.tiling->windows;
    const auto& spans = f.tiling->spans;
    auto problem = std::make_unique<ceres::Problem>();
    auto& theta = f.theta;
    for (int i = 0; i < kNumParameters; ++i) problem->AddParameterBlock(&theta[i], 1);
    for (size_t w = 0; w < windows.size(); ++w) {
      WindowResidual residual{&windows[w], wc};
      if (linked && spans[w].linked) {
        problem->AddResidualBlock(new LinkedWindowCost(residual), nullptr,
                                  {f.states[w].data(), &theta[0], &theta[1], &theta[2],
                                   &theta[3], &theta[4], f.states[w + 1].data()});
      } else {
        residual.continuity = false;
        auto* functor = new WindowResidual(residual);
        problem->AddResidualBlock(
            new ceres::AutoDiffCostFunction<WindowResidual, ceres::DYNAMIC, 6, 1, 1, 1, 1, 1>(
                functor, functor->NumResiduals()),
            nullptr, f.states[w].data(), &theta[0], &theta[1], &theta[2], &theta[3],
            &theta[4]);
      }
    }
    for (int i = 0; i < kNumParameters; ++i) {
      if (!is_estimated(static_cast<Parameter>(i))) problem->SetParameterBlockConstant(&theta[i]);
    }
    if (is_estimated(Parameter::kFriction)) problem->SetParameterLowerBound(&theta[2], 0, 0.0);
    return problem;
  };
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  auto solve = [&](ceres::Problem* problem, Fit& f) {
    ceres::Solve(so, problem, &f.summary);
    f.iterations += static_cast<int>(f.summary.iterations.size()) - 1;
  };
  // From a start: the window states alone, each window on its own, with the parameters at
  // their start (from states guessed off noisy poses, a joint first step tends to trade
  // mass for state errors and slide into the light-target local minimum); then everything,
  // the windows still unlinked, so that each window's state is free to follow its own poses
  // while the parameters find their basin (linked from mu 0.3, the one long trajectory can
  // settle in a wrong minimum: on the noise-free paper log I_t +63 %, mu +63 %, with the
  // right mu / I_t; without links the final solve is this one); then everything linked.
  auto fit_from_start = [&](const WindowConstants& wc, Fit& f, bool final_solve) {
    auto problem = build(wc, false, f);
    for (Parameter p : options.estimate) {
      problem->SetParameterBlockConstant(&f.theta[static_cast<int>(p)]);
    }
    solve(problem.get(), f);
    if (f.tiling->linked) {
      for (Parameter p : options.estimate) {
        problem->SetParameterBlockVariable(&f.theta[static_cast<int>(p)]);
      }
      solve(problem.get(), f);
    }
    if (!final_solve) return;
    problem = build(wc, true, f);
    solve(problem.get(), f);
    f.initial_cost = f.summary.initial_cost;
    f.converged = f.summary.termination_type == ceres::CONVERGENCE;
  };
  auto make_fit = [&](const PhysicalParams& from, const Tiling* tiling) {
    Fit f;
    f.tiling = tiling;
    f.theta = to_theta(from);
    f.states = tiling->guessed_states;
    return f;
  };

  // The pose residuals of every window (sigma units, without the robust loss).
  auto pose_residuals = [&](const WindowConstants& wc, const Fit& f) {
    const auto& windows = f.tiling->windows;
    WindowConstants plain = wc;
    plain.loss = LossKind::kNone;
    std::vector<PoseResidual> out;
    for (size_t w = 0; w < windows.size(); ++w) {
      WindowResidual residual{&windows[w], plain};
      residual.continuity = false;
      std::vector<double> r(residual.NumResiduals());
      const auto& th = f.theta;
      residual(f.states[w].data(), &th[0], &th[1], &th[2], &th[3], &th[4], r.data());
      for (size_t j = 0; j < windows[w].times.size(); ++j) {
        out.push_back(
            {windows[w].times[j], static_cast<int>(w), r[3 * j], r[3 * j + 1], r[3 * j + 2]});
      }
    }
    return out;
  };

  WindowConstants fc = c;  // the constants of the final solves
  fc.loss = options.loss;
  fc.loss_scale = options.loss_scale;
  std::vector<Fit> fits(start_points.size());
  int first_parallel = 0;
  if (measure_sigmas) {
    // With unknown sigmas a first fit from the default start, without the robust loss,
    // measures them; every start is then fitted with them (the weights between position
    // and attitude, the loss scale, the continuity tolerance and the covariance all need
    // the right sigmas, and the starts' costs must be comparable).
    Fit& f = fits[0];
    f = make_fit(start_points[0], tilings[0].get());
    WindowConstants plain = c;
    plain.loss = LossKind::kNone;
    fit_from_start(plain, f, true);
    const double first_initial_cost = f.initial_cost;
    double sp = 0, sa = 0;
    const std::vector<PoseResidual> r = pose_residuals(plain, f);
    const double n = static_cast<double>(r.size());
    for (const PoseResidual& e : r) {
      sp += e.x * e.x + e.y * e.y;
      sa += e.theta * e.theta;
    }
    // Share the fitted unknowns' dof out evenly: 6 per continuous trajectory (a span).
    int trajectories = 0;
    for (const WindowSpan& span : tilings[0]->spans) trajectories += span.linked ? 0 : 1;
    const double dof = std::max(
        1.0, 3.0 * n - 6.0 * trajectories - static_cast<double>(options.estimate.size()));
    const double scale = 3.0 * n / dof;
    c.sigma_position = std::max(1e-9, c.sigma_position * std::sqrt(scale * sp / (2.0 * n)));
    c.sigma_angle = std::max(1e-9, c.sigma_angle * std::sqrt(scale * sa / n));
    fc.sigma_position = c.sigma_position;
    fc.sigma_angle = c.sigma_angle;
    auto problem = build(fc, true, f);
    solve(problem.get(), f);
    f.initial_cost = first_initial_cost;
    f.converged = f.summary.termination_type == ceres::CONVERGENCE;
    first_parallel = 1;
  }
  const int threads =
      options.threads > 0 ? options.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  ParallelFor(static_cast<int>(fits.size()) - first_parallel, threads, [&](int k) {
    Fit& f = fits[first_parallel + k];
    f = make_fit(start_points[first_parallel + k], tilings[0].get());
    fit_from_start(fc, f, true);
  });
  // The answer: the lowest converged minimum (else the lowest cost, reported as such).
  auto lowest = [&] {
    int best = -1;
    for (int k = 0; k < static_cast<int>(fits.size()); ++k) {
      const bool better =
          best < 0 || (fits[k].converged && !fits[best].converged) ||
          (fits[k].converged == fits[best].converged &&
           fits[k].summary.final_cost < fits[best].summary.final_cost);
      if (better) best = k;
    }
    return best;
  };
  int best = lowest();
  // Residuals that are not noise: the mean of each half window's pose residuals per channel
  // (clipped at 3 sigma, so that an outlier does not count), in units of its own sd. A
  // trajectory in a wrong branch (a light contact that the model misses, or makes) is off
  // by tenths of a sigma for seconds: z of 5-15; noise gives |z| < 4.5 but once in 10^5.
  auto systematic = [&](const Fit& f) {
    std::vector<SystematicResidual> found;
    const std::vector<PoseResidual> r = pose_residuals(fc, f);
    const auto& windows = f.tiling->windows;
    size_t at = 0;
    for (size_t w = 0; w < windows.size(); ++w) {
      const size_t n = windows[w].times.size();
      for (int half = 0; half < 2; ++half) {
        const size_t from = at + (half ? n / 2 : 0), to = at + (half ? n : n / 2);
        if (to - from < 20) continue;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (size_t i = from; i < to; ++i) {
          sum += Eigen::Vector3d(r[i].x, r[i].y, r[i].theta).cwiseMax(-3.0).cwiseMin(3.0);
        }
        const Eigen::Vector3d z = sum / std::sqrt(static_cast<double>(to - from));
        const double worst = z.cwiseAbs().maxCoeff();
        if (worst > 4.5) found.push_back({r[from].t, r[to - 1].t, worst});
      }
      at += n;
    }
    return found;
  };
  std::vector<SystematicResidual> misfit =
      fits[best].converged ? systematic(fits[best]) : std::vector<SystematicResidual>{};
  if ((!misfit.empty() || !fits[best].converged) && tilings[0]->linked) {
    // (Also when no start converged: another tiling is another path to the minimum.)
    // Contacts switch on and off: a trajectory that misses a light touch gets no gradient
    // towards it, and Levenberg-Marquardt settles in that branch (the seed-104 log of
    // docs/estimation.md). Other window lengths cut the log elsewhere, and their unlinked
    // first solves put the touch back in or leave it out anew: refit from the default start
    // with each, keep the lowest.
    const size_t first_retry = fits.size();
    for (double f : {2.0 / 3.0, 0.5, 4.0 / 3.0}) {
      tilings.push_back(make_tiling(f * options.max_window));
      start_points.push_back(start_points[0]);
      fits.emplace_back();
    }
    ParallelFor(static_cast<int>(fits.size() - first_retry), threads, [&](int k) {
      Fit& f = fits[first_retry + k];
      f = make_fit(start_points[first_retry + k], tilings[1 + k].get());
      fit_from_start(fc, f, true);
    });
    best = lowest();
    misfit = fits[best].converged ? systematic(fits[best]) : std::vector<SystematicResidual>{};
  }
  for (const SystematicResidual& m : misfit) {
    result.warnings.push_back(fmt::format(
        "the residuals of {:.2f}-{:.2f} s are not noise (a mean of {:.1f} sds): the fitted "
        "trajectory misses the poses there, as when the model misses or makes a light contact; "
        "the fit may be in a wrong local minimum and its intervals do not hold",
        m.from, m.to, m.z));
  }
  for (const Fit& f : fits) result.iterations += f.iterations;
  const ceres::Solver::Summary summary = fits[best].summary;
  result.initial_cost = fits[0].initial_cost;
  Fit answer;
  answer.tiling = fits[best].tiling;
  answer.theta = fits[best].theta;
  answer.states = fits[best].states;
  auto problem = build(fc, true, answer);
  std::array<double, kNumParameters>& theta = answer.theta;
  std::vector<std::array<double, 6>>& states = answer.states;
  const auto& windows = answer.tiling->windows;
  const auto& spans = answer.tiling->spans;
  result.windows = answer.tiling->info;
  result.max_window = answer.tiling->max_window;
  result.residuals = pose_residuals(c, answer);
  // The continuity defects at the solution, in sigma units (a check that the windows join).
  for (size_t w = 0; w < windows.size(); ++w) {
    if (!spans[w].linked) continue;
    const WindowResidual residual{&windows[w], c};
    std::vector<double> r(residual.NumResiduals());
    std::vector<const double*> blocks{states[w].data(), &theta[0], &theta[1], &theta[2],
                                      &theta[3], &theta[4], states[w + 1].data()};
    LinkedWindowCost(residual).Evaluate(blocks.data(), r.data(), nullptr);
    double largest = 0.0;
    for (int i = 0; i < 6; ++i) {
      largest = std::max(largest, std::abs(r[r.size() - 6 + i]) * kContinuityTolerance);
    }
    result.windows[w].defect = largest;
  }
  result.final_cost = summary.final_cost;
  result.converged = fits[best].converged;
  result.solver_report = summary.BriefReport();
  result.sigma_position = c.sigma_position;
  result.sigma_angle = c.sigma_angle;
  result.num_residuals = summary.num_residuals;
  const double dof = std::max(1, summary.num_residuals - summary.num_effective_parameters);
  result.reduced_chi2 = 2.0 * summary.final_cost / dof;

  // Uncertainty of the estimated physical parameters.
  const int ne = static_cast<int>(options.estimate.size());
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(ne, ne, NAN);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.num_threads = 1;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int a = 0; a < ne; ++a) {
    for (int b = a; b < ne; ++b) {
      blocks.emplace_back(&theta[static_cast<int>(options.estimate[a])],
                          &theta[static_cast<int>(options.estimate[b])]);
    }
  }
  auto read_covariance = [&](const ceres::Covariance& from) {
    for (int a = 0; a < ne; ++a) {
      for (int b = 0; b < ne; ++b) {
        double v = NAN;
        from.GetCovarianceBlock(&theta[static_cast<int>(options.estimate[a])],
                                &theta[static_cast<int>(options.estimate[b])], &v);
        cov(a, b) = v;
      }
    }
  };
  // The Jacobian at the solution, estimated parameters first, then the window states, and
  // its columns' norms. Ceres computes the covariance in each block's tangent space, and a
  // diagonal manifold per block puts that space in Jacobi-scaled coordinates, so that the
  // stiff continuity rows (1000 times a pose) do not make a well-determined problem look
  // rank-deficient to its condition-number test (on the paper-experiment log: 1e-17).
  ceres::CRSMatrix crs;
  ceres::Problem::EvaluateOptions eo;
  for (Parameter p : options.estimate) eo.parameter_blocks.push_back(&theta[static_cast<int>(p)]);
  for (auto& state : states) eo.parameter_blocks.push_back(state.data());
  problem->Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(crs.num_cols, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i) {
      for (int j = crs.rows[row]; j < crs.rows[row + 1]; ++j) {
        jtj(crs.cols[i], crs.cols[j]) += crs.values[i] * crs.values[j];
      }
    }
  }
  Eigen::VectorXd scale = jtj.diagonal().cwiseSqrt();
  for (int i = 0; i < scale.size(); ++i) scale(i) = scale(i) > 0 ? 1.0 / scale(i) : 1.0;
  {
    int column = 0;
    for (double* block : eo.parameter_blocks) {
      const int size = problem->ParameterBlockSize(block);
      problem->SetManifold(block, new ScaledManifold(scale.segment(column, size)));
      column += size;
    }
  }
  bool have_covariance = covariance.Compute(blocks, problem.get());
  std::vector<Parameter> degenerate;
  if (have_covariance) {
    read_covariance(covariance);
  } else {
    // Name the parameters in the Jacobian's null space (columns scaled to unit norm).
    const Eigen::MatrixXd normalized = scale.asDiagonal() * jtj * scale.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normalized);
    const double top = eig.eigenvalues().maxCoeff();
    for (int v = 0; v < eig.eigenvalues().size(); ++v) {
      if (eig.eigenvalues()(v) > 1e-10 * top) continue;
      // A null direction that involves the parameters at all (in the scaled coordinates),
      // read back in the parameters' own coordinates (log m, log I, mu, log K, log C: all
      // relative), where the joint scaling of m, I, K and C is (1, 1, 0, 1, 1).
      const Eigen::VectorXd u = eig.eigenvectors().col(v);
      if (u.head(ne).norm() < 0.1) continue;  // only window states (no parameter)
      const Eigen::VectorXd direction = (u.array() * scale.array()).head(ne).matrix();
      const double largest = direction.cwiseAbs().maxCoeff();
      for (int a = 0; a < ne; ++a) {
        if (std::abs(direction(a)) > 0.1 * largest &&
            std::find(degenerate.begin(), degenerate.end(), options.estimate[a]) ==
                degenerate.end()) {
          degenerate.push_back(options.estimate[a]);
        }
      }
    }
    std::sort(degenerate.begin(), degenerate.end());
    if (degenerate.empty()) degenerate = options.estimate;
    result.notes.push_back(fmt::format(
        "the Jacobian is rank-deficient: the log cannot separate {} (e.g. scaling mass, "
        "inertia, stiffness and damping together leaves the motion unchanged; friction needs "
        "slip)",
        JoinNames(degenerate)));
    // The others are still determined (they lie off the null space): their sds come from the
    // pseudo-inverse of J^T J, whose null space holds the degenerate combination.
    ceres::Covariance::Options po = co;
    po.null_space_rank = -1;
    po.min_reciprocal_condition_number = 1e-14;
    ceres::Covariance pseudo(po);
    if (degenerate.size() < options.estimate.size() && pseudo.Compute(blocks, problem.get())) {
      read_covariance(pseudo);
      have_covariance = true;
    }
  }

  for (int a = 0; a < ne; ++a) {
    const Parameter p = options.estimate[a];
    const int i = static_cast<int>(p);
    ParameterEstimate e;
    e.parameter = p;
    e.truth = Get(truth, p);
    const double value = IsLogParameter(p) ? std::exp(theta[i]) : theta[i];
    const double sd_internal = std::sqrt(std::max(0.0, cov(a, a)));
    const double sd = IsLogParameter(p) ? value * sd_internal : sd_internal;  // delta method
    if (std::find(degenerate.begin(), degenerate.end(), p) != degenerate.end()) {
      e.identifiable = false;
      e.reason = "rank-deficient Jacobian";
    } else if (!have_covariance) {
      e.value = value;  // identifiable, but its sd needs the full covariance
    } else if (!(sd <= std::abs(value))) {
      e.identifiable = false;
      e.reason = fmt::format("relative sd {:.3g} > 1", sd / std::abs(value));
      result.notes.push_back(fmt::format("{} is not identifiable from this log: {}",
                                         ParameterName(p), e.reason));
    } else {
      e.value = value;
      e.sd = sd;
    }
    if (!result.converged) {
      // Where the solver stopped is not an estimate, and its covariance is not the
      // uncertainty of one: give the value in words only. Whether the log could identify
      // the parameter is not known either.
      e.converged = false;
      e.identifiable = false;
      e.reason = fmt::format("the fit did not converge (stopped at {:.4g})", value);
      e.value = NAN;
      e.sd = NAN;
    }
    result.parameters.push_back(e);
  }
  if (!result.converged) {
    result.notes.push_back(fmt::format(
        "the fit did not converge from any of the {} start{} ({} iterations in all; the "
        "lowest stopped with {}): no parameter is reported; rerun with more --max-iterations "
        "or other starting values (--start-mass, --start-inertia, --start-friction)",
        fits.size(), fits.size() == 1 ? "" : "s", result.iterations,
        ceres::TerminationTypeToString(summary.termination_type)));
  }
  result.correlation = Eigen::MatrixXd::Constant(ne, ne, NAN);
  for (int a = 0; a < ne; ++a) {
    for (int b = 0; b < ne; ++b) {
      if (result.parameters[a].identifiable && result.parameters[b].identifiable &&
          have_covariance) {
        result.correlation(a, b) = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
      }
    }
  }

  // Every start, and the distinct minima the converged ones reached: the same minimum when
  // every estimated parameter agrees within a tenth of its sd (1e-4 in the log coordinates
  // when there is no sd) and the chi-squares within 0.1.
  std::vector<int> order(fits.size());
  for (size_t k = 0; k < fits.size(); ++k) order[k] = static_cast<int>(k);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    return fits[x].summary.final_cost < fits[y].summary.final_cost;
  });
  result.starts.resize(fits.size());
  std::vector<int> representative;  // a fit per minimum
  Eigen::MatrixXd inverse_cov = Eigen::MatrixXd::Constant(ne, ne, NAN);
  if (have_covariance && cov.allFinite()) {
    Eigen::FullPivLU<Eigen::MatrixXd> lu(cov);
    if (lu.isInvertible()) inverse_cov = lu.inverse();
  }
  for (int k : order) {
    const Fit& f = fits[k];
    StartRecord& rec = result.starts[k];
    for (Parameter p : options.estimate) Ref(rec.start, p) = Get(start_points[k], p);
    rec.max_window = f.tiling->max_window;
    rec.converged = f.converged;
    rec.final_cost = f.summary.final_cost;
    rec.iterations = f.iterations;
    if (!f.converged) continue;
    int found = -1;
    for (size_t m = 0; m < representative.size() && found < 0; ++m) {
      const Fit& g = fits[representative[m]];
      const double dchi2 = std::abs(2.0 * (f.summary.final_cost - g.summary.final_cost));
      bool same = dchi2 < 0.1;
      for (int a = 0; a < ne && same; ++a) {
        const int i = static_cast<int>(options.estimate[a]);
        const double sd = std::sqrt(std::max(0.0, cov(a, a)));
        const double tol = std::isfinite(sd) && sd > 0 ? std::max(0.1 * sd, 1e-6) : 1e-4;
        same = std::abs(f.theta[i] - g.theta[i]) < tol;
      }
      if (!same && inverse_cov.allFinite()) {
        // Points of one quadratic bowl: within 3 sds of each other (Mahalanobis, with the
        // answer's covariance) and no higher than the bowl puts them. Along the I_t-mu
        // valley, fits from other tilings stop a fraction of an sd apart at chi-square
        // differences below 1; a separate minimum lies far off, or far too high.
        Eigen::VectorXd d(ne);
        for (int a = 0; a < ne; ++a) {
          const int i = static_cast<int>(options.estimate[a]);
          d(a) = f.theta[i] - g.theta[i];
        }
        const double d2 = d.dot(inverse_cov * d);
        same = d2 < 9.0 && dchi2 < d2 + 1.0;
      }
      if (same) found = static_cast<int>(m);
    }
    if (found < 0) {
      found = static_cast<int>(representative.size());
      representative.push_back(k);
      LocalMinimum m;
      m.cost = f.summary.final_cost;
      m.params = physical(f.theta);
      result.minima.push_back(m);
    }
    result.minima[found].starts.push_back(k);
    rec.minimum = found;
  }
  if (!result.minima.empty()) {
    const double lowest = result.minima[0].cost;
    for (LocalMinimum& m : result.minima) m.delta_chi2 = 2.0 * (m.cost - lowest);
  }
  for (size_t m = 1; m < result.minima.size(); ++m) {
    const LocalMinimum& other = result.minima[m];
    if (!(other.delta_chi2 < kCloseMinimumChi2)) continue;
    std::string where;
    for (Parameter p : options.estimate) {
      where += fmt::format("{}{} {:.5g}", where.empty() ? "" : ", ", ParameterName(p),
                           Get(other.params, p));
    }
    result.warnings.push_back(fmt::format(
        "a second minimum only {:.2f} higher in chi-square ({}) is nearly as good as the "
        "answer: the log hardly chooses between them",
        other.delta_chi2, where));
  }

  // Profile-likelihood intervals: for each estimated parameter and side, the value where
  // the chi-square, minimized over everything else, is kProfileChi2 above the minimum.
  // The signed root z = +-sqrt(delta chi2) is close to linear in the parameter (exactly so
  // for a linear model), so a secant from +-1.96 sd converges in 2-4 refits.
  const double best_cost = summary.final_cost;
  struct ProfileSide {
    double bound = NAN;         // internal coordinates
    double lowest_delta = 0.0;  // < 0: the profile found a lower chi-square
    double lowest_at = NAN;
  };
  std::vector<ProfileSide> sides(2 * ne);
  if (options.profile && result.converged && have_covariance) {
    ParallelFor(2 * ne, threads, [&](int task) {
      const int a = task / 2;
      const double side = task % 2 ? 1.0 : -1.0;
      const ParameterEstimate& e = result.parameters[a];
      if (!e.identifiable || !std::isfinite(e.sd)) return;
      const int i = static_cast<int>(options.estimate[a]);
      const bool bounded = options.estimate[a] == Parameter::kFriction;
      const double x_hat = theta[i], sd = std::sqrt(cov(a, a));
      ProfileSide& out = sides[task];
      Fit f;
      f.tiling = answer.tiling;
      f.theta = theta;
      f.states = states;
      auto delta = [&](double x, bool* ok) {
        f.theta[i] = x;
        auto pp = build(fc, true, f);
        pp->SetParameterBlockConstant(&f.theta[i]);
        ceres::Solver::Summary ps;
        ceres::Solve(so, pp.get(), &ps);
        *ok = ps.termination_type == ceres::CONVERGENCE;
        if (!*ok) {
          // Once more from the answer itself, with three times the iterations: the warm
          // start from the previous trial can sit badly after a long secant step.
          f.theta = theta;
          f.states = states;
          f.theta[i] = x;
          pp = build(fc, true, f);
          pp->SetParameterBlockConstant(&f.theta[i]);
          ceres::Solver::Options longer = so;
          longer.max_num_iterations = 3 * so.max_num_iterations;
          ceres::Solve(longer, pp.get(), &ps);
          *ok = ps.termination_type == ceres::CONVERGENCE;
        }
        const double d = 2.0 * (ps.final_cost - best_cost);
        if (d < out.lowest_delta) {
          out.lowest_delta = d;
          out.lowest_at = x;
        }
        return d;
      };
      const double target = std::sqrt(kProfileChi2);
      double x_prev = x_hat, z_prev = 0.0;
      double x = x_hat + side * target * sd;
      for (int it = 0; it < 8; ++it) {
        if (bounded && x < 0.0) x = 0.0;
        bool ok = false;
        const double z = std::sqrt(std::max(0.0, delta(x, &ok)));
        if (!ok) return;
        if (std::abs(z - target) < 0.02 * target) {
          out.bound = x;
          return;
        }
        if (bounded && x == 0.0 && z < target) {
          out.bound = 0.0;  // even mu = 0 is inside the interval
          return;
        }
        const double slope = (z - z_prev) / (x - x_prev);
        double step = slope * side > 0.0 ? (target - z) / slope : 2.0 * (x - x_hat);
        // At most four times, at least a quarter of, the distance from the minimum.
        const double reach = std::abs(x - x_hat);
        double next = x + step;
        const double dist = (next - x_hat) * side;
        if (dist > 4.0 * reach) next = x_hat + side * 4.0 * reach;
        if (dist < 0.25 * reach) next = x_hat + side * 0.25 * reach;
        x_prev = x;
        z_prev = z;
        x = next;
      }
    });
  }
  for (int a = 0; a < ne; ++a) {
    ParameterEstimate& e = result.parameters[a];
    const Parameter p = options.estimate[a];
    for (int side = 0; side < 2; ++side) {
      const ProfileSide& ps = sides[2 * a + side];
      const double v = IsLogParameter(p) ? std::exp(ps.bound) : ps.bound;
      (side ? e.profile_upper : e.profile_lower) = v;
      if (ps.lowest_delta < -0.1) {
        result.warnings.push_back(fmt::format(
            "profiling {} found a chi-square {:.2f} below the answer's (at {} = {:.5g}): the "
            "fit had not reached its minimum; try --starts 5 or other starting values",
            ParameterName(p), -ps.lowest_delta, ParameterName(p),
            IsLogParameter(p) ? std::exp(ps.lowest_at) : ps.lowest_at));
      }
    }
    if (!options.profile || !e.identifiable || !std::isfinite(e.sd)) continue;
    const double h = 1.96 * e.sd;
    const double lo = e.value - e.profile_lower, hi = e.profile_upper - e.value;
    auto agrees = [&](double half) { return half >= 0.8 * h && half <= 1.25 * h; };
    if (!std::isfinite(e.profile_lower) || !std::isfinite(e.profile_upper)) {
      e.profile_agrees = false;
      result.warnings.push_back(fmt::format(
          "the profile-likelihood interval of {} could not be completed (a refit with {} "
          "held did not converge); only the covariance's sd is given",
          ParameterName(p), ParameterName(p)));
    } else if (!agrees(lo) || !agrees(hi)) {
      e.profile_agrees = false;
      result.warnings.push_back(fmt::format(
          "{}: the profile-likelihood 95 % interval [{:.5g}, {:.5g}] and the covariance's "
          "value +- 1.96 sd [{:.5g}, {:.5g}] disagree (half-widths {:.2f} and {:.2f} times "
          "1.96 sd): the model is not linear in {} over its uncertainty; use the profile "
          "interval",
          ParameterName(p), e.profile_lower, e.profile_upper, e.value - h, e.value + h, lo / h,
          hi / h, ParameterName(p)));
    }
  }

  // Correlations beyond 0.95: the log determines a ratio (or product) better than its parts.
  for (int a = 0; a < ne; ++a) {
    for (int b = a + 1; b < ne; ++b) {
      const double rho = result.correlation(a, b);
      if (!(std::abs(rho) > 0.95)) continue;
      const ParameterEstimate& pa = result.parameters[a];
      const ParameterEstimate& pb = result.parameters[b];
      DeterminedCombination d;
      d.a = pa.parameter;
      d.b = pb.parameter;
      d.correlation = rho;
      d.ratio = rho > 0;
      d.value = d.ratio ? pa.value / pb.value : pa.value * pb.value;
      const double ra = pa.sd / std::abs(pa.value), rb = pb.sd / std::abs(pb.value);
      d.relative_sd =
          std::sqrt(std::max(0.0, ra * ra + rb * rb + (d.ratio ? -2.0 : 2.0) * rho * ra * rb));
      result.combinations.push_back(d);
    }
  }

  if (!result.converged) {
    result.outcome = Outcome::kNotConverged;
  } else {
    const bool all = std::all_of(result.parameters.begin(), result.parameters.end(),
                                 [](const ParameterEstimate& e) { return e.identifiable; });
    result.outcome = all ? Outcome::kEstimated : Outcome::kNotIdentifiable;
  }
  result.wall_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace recap::estimation
