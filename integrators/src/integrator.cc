#include "recap/integrators/integrator.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "arkode_erk_integrator.h"
#include "cvode_integrator.h"
#include "rk4_integrator.h"

namespace recap::integrators {
namespace {

constexpr const char* kAllowedKinds = "\"cvode\", \"arkode-erk\", \"rk4\"";

// Collects "integrator.<key> = <value> is out of range: allowed <range>" for each violation.
class Violations {
 public:
  template <typename T>
  void Add(const char* key, T value, const char* allowed) {
    if (!text_.empty()) text_ += "; ";
    std::ostringstream out;
    out << "integrator." << key << " = " << value << " is out of range: allowed " << allowed;
    text_ += out.str();
  }
  std::string Text() const { return text_; }

 private:
  std::string text_;
};

bool IsFinite(double value) { return std::isfinite(value); }

}  // namespace

IntegratorKind ParseIntegratorKind(const std::string& name) {
  if (name == "cvode") return IntegratorKind::kCvodeBdf;
  if (name == "arkode-erk") return IntegratorKind::kArkodeErk;
  if (name == "rk4") return IntegratorKind::kRk4;
  throw std::invalid_argument("integrator.kind = \"" + name + "\" is unknown: allowed " +
                              kAllowedKinds);
}

std::string ToString(IntegratorKind kind) {
  switch (kind) {
    case IntegratorKind::kCvodeBdf:
      return "cvode";
    case IntegratorKind::kArkodeErk:
      return "arkode-erk";
    case IntegratorKind::kRk4:
      return "rk4";
  }
  return "unknown(" + std::to_string(static_cast<int>(kind)) + ")";
}

std::string IntegratorOptions::Validate() const {
  Violations v;
  if (kind != IntegratorKind::kCvodeBdf && kind != IntegratorKind::kArkodeErk &&
      kind != IntegratorKind::kRk4) {
    v.Add("kind", static_cast<int>(kind), kAllowedKinds);
  }
  // Negated comparisons so that NaN is rejected too.
  if (!(rtol > 0.0 && rtol < 1.0)) v.Add("rtol", rtol, "0 < rtol < 1");
  if (!(atol > 0.0 && IsFinite(atol))) v.Add("atol", atol, "atol > 0 (finite)");
  if (!(max_step >= 0.0 && IsFinite(max_step))) {
    v.Add("max_step", max_step, "max_step >= 0 (0: no limit)");
  }
  if (!(max_order >= 1 && max_order <= 5)) v.Add("max_order", max_order, "1 <= max_order <= 5");
  if (!(initial_step >= 0.0 && IsFinite(initial_step))) {
    v.Add("initial_step", initial_step, "initial_step >= 0 (0: chosen by the integrator)");
  }
  if (!(max_steps >= 1)) v.Add("max_steps", max_steps, "max_steps >= 1");
  if (!(rk4_step > 0.0 && IsFinite(rk4_step))) v.Add("rk4_step", rk4_step, "rk4_step > 0");
  if (!(event_tolerance > 0.0 && IsFinite(event_tolerance))) {
    v.Add("event_tolerance", event_tolerance, "event_tolerance > 0");
  }
  if (!(max_steps_between_jacobians >= 0)) {
    v.Add("max_steps_between_jacobians", max_steps_between_jacobians,
          "max_steps_between_jacobians >= 0 (0: CVODE's default, 51)");
  }
  return v.Text();
}

std::unique_ptr<Integrator> MakeIntegrator(const IntegratorOptions& options) {
  if (std::string error = options.Validate(); !error.empty()) {
    throw std::invalid_argument(error);
  }
  switch (options.kind) {
    case IntegratorKind::kCvodeBdf:
      return std::make_unique<CvodeIntegrator>(options);
    case IntegratorKind::kArkodeErk:
      return std::make_unique<ArkodeErkIntegrator>(options);
    case IntegratorKind::kRk4:
      return std::make_unique<Rk4Integrator>(options);
  }
  throw std::invalid_argument("integrator.kind is unknown");  // unreachable after Validate()
}

}  // namespace recap::integrators
