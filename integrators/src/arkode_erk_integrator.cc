#include "arkode_erk_integrator.h"

#include <arkode/arkode_erkstep.h>

#include <stdexcept>

namespace recap::integrators {
namespace {

void FreeErkStep(void** memory) { ERKStepFree(memory); }

constexpr internal::SolverApi kErkStepApi{
    "ARKODE ERKStep", "ERKStep", ERKStepGetReturnFlagName, FreeErkStep, ERKStepSetErrHandlerFn,
    ERKStepSetUserData, ERKStepSStolerances, ERKStepSetMaxNumSteps, ERKStepSetMaxStep,
    ERKStepSetInitStep, ERKStepRootInit, ERKStepSetRootDirection, ERKStepSetNoInactiveRootWarn,
    ERKStepGetRootInfo, ERKStepGetCurrentTime, ERKStepSetStopTime, ERKStepEvolve, ERKStepGetDky,
    ERKStepGetNumSteps, ERKStepGetNumRhsEvals, ERKStepGetNumErrTestFails, ERKStepGetNumGEvals,
    ARK_NORMAL, ARK_ONE_STEP, ARK_ROOT_RETURN};

}  // namespace

// On failure ARKODE 6.4 returns the time of the failed stage with the state of the last
// step, a mismatched pair: the base reports the starting point of Advance instead.
ArkodeErkIntegrator::ArkodeErkIntegrator(const IntegratorOptions& options)
    : SundialsIntegrator(kErkStepApi, options, /*restore_on_failure=*/true) {}

void* ArkodeErkIntegrator::Create(double t0) {
  void* memory = ERKStepCreate(internal::RhsCallback, t0, SolverState(), Context());
  if (memory == nullptr) throw std::runtime_error("ERKStepCreate failed");
  return memory;
}

void ArkodeErkIntegrator::ReInit(double t) {
  Check(ERKStepReInit(Memory(), internal::RhsCallback, t, SolverState()), "ReInit");
}

}  // namespace recap::integrators
