#include "sundials_support.h"

#include "compiled_sundials_ops.h"

#include <cvodes/cvodes.h>
#include <dlfcn.h>
#include <sundials/sundials_version.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/Core>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#include "recap/integrators/integrator.h"

namespace recap::integrators {

std::string SundialsLibrary() {
  char version[64] = "unknown";
  SUNDIALSGetVersion(version, static_cast<int>(sizeof version));
  Dl_info info{};
  const bool found = dladdr(reinterpret_cast<void*>(&CVodeCreate), &info) != 0 &&
                     info.dli_fname != nullptr;
  const std::string file = found ? info.dli_fname : "library file unknown";
  std::string text = std::string("SUNDIALS ") + version + " (" + file + ")";
  if (file.rfind(RECAP_SUNDIALS_OPTIMISED_PREFIX "/", 0) == 0) {
    text += ": Debian's source built with optimisation (scripts/build-sundials)";
  } else if (file.rfind("/usr/lib/", 0) == 0) {
    text += ": Debian's binary, compiled without optimisation (scripts/build-sundials makes "
            "a run about 10 % faster)";
  }
  return text;
}

}  // namespace recap::integrators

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
  InstallCompiledVectorOps(vector);
  return VectorPtr(vector);
}

VectorPtr MakeSerialVector(std::span<double> data, SUNContext context) {
  N_Vector vector =
      N_VMake_Serial(static_cast<sunindextype>(data.size()), data.data(), context);
  if (vector == nullptr) throw std::runtime_error("N_VMake_Serial failed");
  InstallCompiledVectorOps(vector);
  return VectorPtr(vector);
}

std::string TakeFlagName(char* malloced_name) {
  std::unique_ptr<char, decltype(&std::free)> owner(malloced_name, &std::free);
  return owner ? std::string(owner.get()) : std::string("unknown flag");
}

namespace {

// The full state for the system: x itself, or (with quadratures) the solver's part copied
// into the bridge's full vector.
std::span<const double> FullState(CallbackBridge& bridge, N_Vector x) {
  if (bridge.quadratures == 0) return Data(x, bridge.size);
  const double* data = N_VGetArrayPointer(x);
  std::copy(data, data + bridge.solver_size, bridge.x.begin());
  return {bridge.x.data(), bridge.x.size()};
}

}  // namespace

int RhsCallback(realtype t, N_Vector x, N_Vector xdot, void* user_data) {
  CallbackBridge& bridge = Bridge(user_data);
  if (bridge.quadratures == 0) {
    return CallRhs(*bridge.system, t, Data(x, bridge.size), Data(xdot, bridge.size),
                   bridge.errors);
  }
  const int code = CallRhs(*bridge.system, t, FullState(bridge, x),
                           std::span<double>(bridge.xdot.data(), bridge.xdot.size()),
                           bridge.errors);
  std::copy(bridge.xdot.begin(), bridge.xdot.begin() + bridge.solver_size,
            N_VGetArrayPointer(xdot));
  return code;
}

int QuadratureRhsCallback(realtype t, N_Vector x, N_Vector qdot, void* user_data) {
  CallbackBridge& bridge = Bridge(user_data);
  const int code = CallQuadratureRhs(*bridge.system, t, FullState(bridge, x),
                                     std::span<double>(bridge.xdot.data(), bridge.xdot.size()),
                                     bridge.errors);
  std::copy(bridge.xdot.begin() + bridge.solver_size, bridge.xdot.end(),
            N_VGetArrayPointer(qdot));
  return code;
}

int EventsCallback(realtype t, N_Vector x, realtype* g, void* user_data) {
  CallbackBridge& bridge = Bridge(user_data);
  return CallEvents(*bridge.system, t, FullState(bridge, x),
                    std::span<double>(g, static_cast<std::size_t>(bridge.num_events)),
                    bridge.errors);
}

int JacobianCallback(realtype t, N_Vector x, N_Vector /*fx*/, SUNMatrix jacobian, void* user_data,
                     N_Vector /*tmp1*/, N_Vector /*tmp2*/, N_Vector /*tmp3*/) {
  CallbackBridge& bridge = Bridge(user_data);
  try {
    // SUNDenseMatrix stores its columns contiguously: the same layout as Eigen's default.
    const int n = bridge.solver_size;
    Eigen::Map<Eigen::MatrixXd> J(SUNDenseMatrix_Data(jacobian), n, n);
    J.setZero();  // systems may fill only the structural non-zeros
    const int code = bridge.system->Jacobian(t, FullState(bridge, x), J);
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

std::string DescribeFailure(const char* solver, const std::string& flag_name,
                            const CallbackBridge& bridge) {
  std::string text = std::string(solver) + " failed (" + flag_name + ")";
  if (!bridge.solver_message.empty()) text += ": " + bridge.solver_message;
  if (!bridge.errors.Empty()) text += "; " + bridge.errors.Text();
  return text;
}

}  // namespace recap::integrators::internal
