// Private helpers shared by the three integrators: guarded calls of OdeSystem methods,
// argument checks of Advance and the statistics bookkeeping across restarts.
#pragma once

#include <span>
#include <string>

#include "recap/integrators/integrator.h"
#include "recap/integrators/ode.h"

namespace recap::integrators::internal {

// The first unrecoverable failure reported by a call of the OdeSystem since Clear().
// Text is composed only when something failed, so the success path does not allocate.
class CallbackErrors {
 public:
  void Clear() { first_error_.clear(); }
  bool Empty() const { return first_error_.empty(); }
  const std::string& Text() const { return first_error_; }
  // Keeps the first message: later ones are usually consequences of it.
  void Record(const char* what, double t, int code) noexcept;
  void RecordException(const char* what, double t, const char* exception_text) noexcept;

 private:
  std::string first_error_;
};

// These never throw. They return 0 on success, a positive value for a recoverable failure
// (Rhs, Jacobian) and -1 for an unrecoverable one or an exception (stored in `errors`).
int CallRhs(OdeSystem& system, double t, std::span<const double> x, std::span<double> xdot,
            CallbackErrors& errors) noexcept;
int CallQuadratureRhs(OdeSystem& system, double t, std::span<const double> x,
                      std::span<double> xdot, CallbackErrors& errors) noexcept;
int CallEvents(OdeSystem& system, double t, std::span<const double> x, std::span<double> g,
               CallbackErrors& errors) noexcept;

// Throws std::invalid_argument unless the system and x0 fit together, NumEvents() >= 0 and
// 0 <= NumQuadratures() < Size().
void CheckSystemAndState(const OdeSystem& system, std::span<const double> x);

// "" when Advance(t_out, t_stop) is a valid request at time t, else the reason.
std::string CheckAdvanceArguments(bool initialized, double t, double t_out, double t_stop);

AdvanceResult Failure(std::string message);

// True when t_out - t (>= 0) is at the level of rounding in t.
bool WithinRoundoff(double t, double t_out);

// "" when every component is finite, else a message naming the first bad one.
std::string CheckFinite(std::span<const double> x, double t);

// Sum of two sets of counters (restarts included).
IntegratorStats Sum(const IntegratorStats& a, const IntegratorStats& b);

}  // namespace recap::integrators::internal
