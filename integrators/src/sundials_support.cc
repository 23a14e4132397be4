#include "sundials_support.h"

#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/Core>
#include <cstdlib>
#include <exception>
#include <stdexcept>

namespace recap::integrators::internal {
namespace {

// CV_WARNING and ARK_WARNING.
constexpr int kSundialsWarning = 99;

CallbackBridge& Bridge(void* user_data) { return *static_cast<CallbackBridge*>(user_data); }

}  // namespace

ContextPtr MakeContext() {
  SUNContext context = nullptr;
  // SUNDIALS 6.x takes a communicator pointer; nullptr for serial use (7.x: SUN_COMM_NULL).
  if (SUNContext_Create(nullptr, &context) != 0 || context == nullptr) {
    throw std::runtime_error("SUNContext_Create failed");
  }
  return ContextPtr(context);
}

VectorPtr MakeSerialVector(int size, SUNContext context) {
  N_Vector vector = N_VNew_Serial(static_cast<sunindextype>(size), context);
  if (vector == nullptr) throw std::runtime_error("N_VNew_Serial failed");
  return VectorPtr(vector);
}

std::string TakeFlagName(char* malloced_name) {
  std::unique_ptr<char, decltype(&std::free)> owner(malloced_name, &std::free);
  return owner ? std::string(owner.get()) : std::string("unknown flag");
}

int RhsCallback(realtype t, N_Vector x, N_Vector xdot, void* user_data) {
  CallbackBridge& bridge = Bridge(user_data);
  return CallRhs(*bridge.system, t, Data(x, bridge.size), Data(xdot, bridge.size), bridge.errors);
}

int EventsCallback(realtype t, N_Vector x, realtype* g, void* user_data) {
  CallbackBridge& bridge = Bridge(user_data);
  return CallEvents(*bridge.system, t, Data(x, bridge.size),
                    std::span<double>(g, static_cast<std::size_t>(bridge.num_events)),
                    bridge.errors);
}

int JacobianCallback(realtype t, N_Vector x, N_Vector /*fx*/, SUNMatrix jacobian, void* user_data,
                     N_Vector /*tmp1*/, N_Vector /*tmp2*/, N_Vector /*tmp3*/) {
  CallbackBridge& bridge = Bridge(user_data);
  try {
    // SUNDenseMatrix stores its columns contiguously: the same layout as Eigen's default.
    Eigen::Map<Eigen::MatrixXd> J(SUNDenseMatrix_Data(jacobian), bridge.size, bridge.size);
    J.setZero();  // systems may fill only the structural non-zeros
    const int code = bridge.system->Jacobian(t, Data(x, bridge.size), J);
    if (code < 0) {
      bridge.errors.Record("OdeSystem::Jacobian", t, code);
      return -1;
    }
    return code;
  } catch (const std::exception& e) {
    bridge.errors.RecordException("OdeSystem::Jacobian", t, e.what());
  } catch (...) {
    bridge.errors.RecordException("OdeSystem::Jacobian", t, "unknown exception");
  }
  return -1;
}

void ErrorHandler(int error_code, const char* module, const char* function, char* message,
                  void* user_data) {
  if (error_code == kSundialsWarning) return;
  CallbackBridge& bridge = Bridge(user_data);
  try {
    bridge.solver_message.assign(module ? module : "?");
    bridge.solver_message += "::";
    bridge.solver_message += function ? function : "?";
    bridge.solver_message += ": ";
    bridge.solver_message += message ? message : "";
  } catch (...) {  // out of memory: the return flag still reports the failure
  }
}

namespace {

// The solver's interpolant on the observed part of its last step.
class SolverDenseOutput final : public DenseOutput {
 public:
  SolverDenseOutput(SteppedAdvance::Solver& solver, N_Vector scratch, int size)
      : solver_(solver), scratch_(scratch), size_(size) {}
  void Evaluate(double t, std::span<double> x) const override {
    solver_.Interpolate(t, scratch_);
    const double* y = N_VGetArrayPointer(scratch_);
    std::copy(y, y + size_, x.data());
  }

 private:
  SteppedAdvance::Solver& solver_;
  N_Vector scratch_;
  int size_;
};

}  // namespace

void SteppedAdvance::Reset(double t) {
  pending_ = false;
  observed_until_ = t;
}

void SteppedAdvance::Observe(Solver& solver, OdeSystem& system, double until, N_Vector scratch) {
  if (!(until > observed_until_)) return;
  const SolverDenseOutput dense(solver, scratch, system.Size());
  system.ObserveSteps(observed_until_, until, dense);
  observed_until_ = until;
}

AdvanceResult SteppedAdvance::Advance(Solver& solver, OdeSystem& system, double t_out,
                                      long max_steps, N_Vector state, N_Vector scratch,
                                      double& t, int& failure_flag) {
  failure_flag = 0;
  for (long steps = 0;;) {
    if (pending_ && pending_time_ <= t_out) {
      pending_ = false;
      Observe(solver, system, pending_time_, scratch);
      solver.Interpolate(pending_time_, state);
      t = pending_time_;
      AdvanceResult result;
      result.status = AdvanceStatus::kEvent;
      for (size_t i = 0; i < pending_roots_.size(); ++i) {
        if (pending_roots_[i] == 0) continue;
        result.events.push_back(static_cast<int>(i));
        result.signs.push_back(pending_roots_[i] > 0 ? 1 : -1);
      }
      return result;
    }
    const double tn = solver.InternalTime();
    if (tn >= t_out) {
      Observe(solver, system, t_out, scratch);
      solver.Interpolate(t_out, state);
      t = t_out;
      return {};
    }
    Observe(solver, system, tn, scratch);  // no root pending here: it would lie beyond tn
    if (++steps > max_steps) {
      return Failure("too much work: max_steps = " + std::to_string(max_steps) +
                     " steps taken in one Advance call before reaching t_out = " +
                     std::to_string(t_out));
    }
    double t_reached = tn;
    const int flag = solver.Step(t_out, &t_reached, pending_roots_);
    if (flag < 0) {
      failure_flag = flag;
      return Failure("");
    }
    if (flag == 1) {
      pending_ = true;
      pending_time_ = t_reached;
    }
  }
}

std::string DescribeFailure(const char* solver, const std::string& flag_name,
                            const CallbackBridge& bridge) {
  std::string text = std::string(solver) + " failed (" + flag_name + ")";
  if (!bridge.solver_message.empty()) text += ": " + bridge.solver_message;
  if (!bridge.errors.Empty()) text += "; " + bridge.errors.Text();
  return text;
}

}  // namespace recap::integrators::internal
