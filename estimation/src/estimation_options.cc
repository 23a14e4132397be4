// Parameter names, units and internal coordinates; option validation; ParallelFor.
#include <fmt/core.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <sstream>
#include <thread>

#include "estimator_parts.h"

namespace recap::estimation {
namespace {

constexpr std::array<const char*, kNumParameters> kNames{"mass", "inertia", "friction",
                                                         "stiffness", "damping"};
constexpr std::array<const char*, kNumParameters> kUnits{"kg", "kg m^2", "-", "N/m", "N s/m"};

}  // namespace

namespace internal {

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

bool IsEstimated(const EstimationOptions& options, Parameter p) {
  return std::find(options.estimate.begin(), options.estimate.end(), p) !=
         options.estimate.end();
}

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

}  // namespace internal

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
  return internal::Ref(copy, p);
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

}  // namespace recap::estimation
