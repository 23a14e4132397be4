#include "common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <stdexcept>

namespace recap::integrators::internal {

void CallbackErrors::Record(const char* what, double t, int code) noexcept {
  if (!first_error_.empty()) return;
  char text[160];
  std::snprintf(text, sizeof(text), "%s returned %d at t = %.17g", what, code, t);
  try {
    first_error_ = text;
  } catch (...) {  // out of memory: the solver's own flag still reports the failure
  }
}

void CallbackErrors::RecordException(const char* what, double t,
                                     const char* exception_text) noexcept {
  if (!first_error_.empty()) return;
  char text[96];
  std::snprintf(text, sizeof(text), "%s threw at t = %.17g: ", what, t);
  try {
    first_error_ = text;
    first_error_ += exception_text;
  } catch (...) {
  }
}

int CallRhs(OdeSystem& system, double t, std::span<const double> x, std::span<double> xdot,
            CallbackErrors& errors) noexcept {
  try {
    const int code = system.Rhs(t, x, xdot);
    if (code < 0) {
      errors.Record("OdeSystem::Rhs", t, code);
      return -1;
    }
    return code;  // 0, or > 0: recoverable, the solver retries with a smaller step
  } catch (const std::exception& e) {
    errors.RecordException("OdeSystem::Rhs", t, e.what());
  } catch (...) {
    errors.RecordException("OdeSystem::Rhs", t, "unknown exception");
  }
  return -1;
}

int CallQuadratureRhs(OdeSystem& system, double t, std::span<const double> x,
                      std::span<double> xdot, CallbackErrors& errors) noexcept {
  try {
    const int code = system.QuadratureRhs(t, x, xdot);
    if (code < 0) {
      errors.Record("OdeSystem::QuadratureRhs", t, code);
      return -1;
    }
    return code;
  } catch (const std::exception& e) {
    errors.RecordException("OdeSystem::QuadratureRhs", t, e.what());
  } catch (...) {
    errors.RecordException("OdeSystem::QuadratureRhs", t, "unknown exception");
  }
  return -1;
}

int CallEvents(OdeSystem& system, double t, std::span<const double> x, std::span<double> g,
               CallbackErrors& errors) noexcept {
  try {
    system.Events(t, x, g);
    return 0;
  } catch (const std::exception& e) {
    errors.RecordException("OdeSystem::Events", t, e.what());
  } catch (...) {
    errors.RecordException("OdeSystem::Events", t, "unknown exception");
  }
  return -1;
}

void CheckSystemAndState(const OdeSystem& system, std::span<const double> x) {
  const int size = system.Size();
  if (size <= 0) {
    throw std::invalid_argument("OdeSystem::Size() = " + std::to_string(size) +
                                " is out of range: allowed Size() >= 1");
  }
  if (x.size() != static_cast<std::size_t>(size)) {
    throw std::invalid_argument("initial state has " + std::to_string(x.size()) +
                                " components but OdeSystem::Size() = " + std::to_string(size));
  }
  if (system.NumQuadratures() < 0 || system.NumQuadratures() >= size) {
    throw std::invalid_argument("OdeSystem::NumQuadratures() = " +
                                std::to_string(system.NumQuadratures()) +
                                " is out of range: allowed 0 <= NumQuadratures() < Size() = " +
                                std::to_string(size));
  }
  if (system.NumEvents() < 0) {
    throw std::invalid_argument("OdeSystem::NumEvents() = " + std::to_string(system.NumEvents()) +
                                " is out of range: allowed NumEvents() >= 0");
  }
}

std::string CheckAdvanceArguments(bool initialized, double t, double t_out, double t_stop) {
  if (!initialized) return "Advance called before Initialize";
  char text[200];
  // Negated comparisons so that NaN is rejected too.
  if (!(t_out >= t)) {
    std::snprintf(text, sizeof(text), "t_out = %.17g is before the current time %.17g", t_out, t);
    return text;
  }
  if (!(t_stop >= t_out) || !std::isfinite(t_stop)) {
    std::snprintf(text, sizeof(text), "t_stop = %.17g must be finite and >= t_out = %.17g", t_stop,
                  t_out);
    return text;
  }
  return "";
}

AdvanceResult Failure(std::string message) {
  AdvanceResult result;
  result.status = AdvanceStatus::kFailure;
  result.message = std::move(message);
  return result;
}

bool WithinRoundoff(double t, double t_out) {
  return t_out - t <=
         4.0 * std::numeric_limits<double>::epsilon() * std::max(std::abs(t), std::abs(t_out));
}

std::string CheckFinite(std::span<const double> x, double t) {
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      char text[160];
      std::snprintf(text, sizeof(text), "state component %zu is %g at t = %.17g", i, x[i], t);
      return text;
    }
  }
  return "";
}

IntegratorStats Sum(const IntegratorStats& a, const IntegratorStats& b) {
  IntegratorStats s;
  s.steps = a.steps + b.steps;
  s.rhs_evaluations = a.rhs_evaluations + b.rhs_evaluations;
  s.jacobian_evaluations = a.jacobian_evaluations + b.jacobian_evaluations;
  s.error_test_failures = a.error_test_failures + b.error_test_failures;
  s.newton_failures = a.newton_failures + b.newton_failures;
  s.event_evaluations = a.event_evaluations + b.event_evaluations;
  s.quadrature_evaluations = a.quadrature_evaluations + b.quadrature_evaluations;
  s.restarts = a.restarts + b.restarts;
  return s;
}

}  // namespace recap::integrators::internal
