// The impacts as the log shows them, the windows cut around them (one tiling per window
// length bound) and the starting guesses: line fits to free poses for the window states, the
// impulse-momentum balance for the mass, and the designed starts around the default.
#include <algorithm>
#include <cmath>

#include "estimator_parts.h"

namespace recap::estimation {
namespace {

using internal::ContactRuns;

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

}  // namespace

namespace internal {

double ObservedGap(const ObservationSample& s, double r_t, const std::array<double, kArms>& r_e) {
  double gap = -INFINITY;
  for (int k = 0; k < kArms; ++k) {
    gap = std::max(gap, r_t + r_e[k] - (s.target.head<2>() - s.arms[k].tip).norm());
  }
  return gap;
}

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

LogView::LogView(const ObservationLog& raw, double margin_)
    : log(raw), filtered(MedianFiltered(raw)), tracks{TipTrack(raw, 0), TipTrack(raw, 1)},
      margin(margin_) {}

std::unique_ptr<Tiling> MakeTiling(const LogView& view, const WindowConstants& c,
                                   const EstimationOptions& options, double max_window) {
  const ObservationLog& log = view.log;
  const ObservationLog& filtered = view.filtered;
  const double margin = view.margin;
  const auto& tracks = view.tracks;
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
}

PhysicalParams DefaultStart(const LogView& view, const WindowConstants& c,
                            const EstimationOptions& options, const PhysicalParams& held) {
  PhysicalParams start;
  start.stiffness = std::isfinite(options.initial.stiffness) ? options.initial.stiffness
                    : std::isfinite(Get(held, Parameter::kStiffness)) ? held.stiffness
                                                                      : 1000.0;
  start.damping = std::isfinite(options.initial.damping) ? options.initial.damping
                  : std::isfinite(Get(held, Parameter::kDamping)) ? held.damping
                                                                  : 10.0;
  start.mass = std::isfinite(options.initial.mass) ? options.initial.mass : 10.0;
  if (!std::isfinite(options.initial.mass) && IsEstimated(options, Parameter::kMass)) {
    const double guess = GuessMass(view.filtered, c, start.stiffness, view.margin);
    if (std::isfinite(guess)) start.mass = guess;
  }
  start.inertia = std::isfinite(options.initial.inertia)
                      ? options.initial.inertia
                      : 0.5 * start.mass * c.target_radius * c.target_radius;
  start.friction = std::isfinite(options.initial.friction) ? options.initial.friction : 0.3;
  return start;
}

std::vector<PhysicalParams> DesignedStarts(const PhysicalParams& start, const WindowConstants& c,
                                           const EstimationOptions& options,
                                           const PhysicalParams& held) {
  std::vector<PhysicalParams> start_points{start};
  const double r2 = c.target_radius * c.target_radius;
  const double design[4][3] = {{-1, -1, +1}, {+1, -1, -1}, {-1, +1, -1}, {+1, +1, +1}};
  const bool mass_estimated = IsEstimated(options, Parameter::kMass);
  for (int d = 0; d < 4 && static_cast<int>(start_points.size()) < options.starts; ++d) {
    PhysicalParams q = start;
    q.mass = start.mass * (design[d][0] < 0 ? 1.0 / 1.6 : 1.6);
    if (IsEstimated(options, Parameter::kInertia)) {
      q.inertia = (design[d][1] < 0 ? 0.2 : 0.8) *
                  (mass_estimated ? q.mass : Get(held, Parameter::kMass)) * r2;
    }
    q.friction = design[d][2] < 0 ? 0.05 : 0.6;
    if (!mass_estimated) q.mass = start.mass;
    start_points.push_back(q);
  }
  return start_points;
}

}  // namespace internal

std::vector<WindowSpan> FindImpactWindows(const ObservationLog& log, double r_t,
                                          const std::array<double, kArms>& r_e,
                                          const EstimationOptions& o, double margin) {
  const auto& s = log.samples;
  const int n = static_cast<int>(s.size());
  const auto runs = internal::ContactRuns(log, r_t, r_e, margin);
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
    for (size_t k = r; k < end_run; ++k)
      cuts.push_back((runs[k].second + runs[k + 1].first) / 2 + 1);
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

}  // namespace recap::estimation
