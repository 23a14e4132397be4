// The robot, target and contact of the paper's simulation (MODEL.md 7.1) and
// experiment (7.2), built from code. Values marked [assumed] in MODEL.md are the
// assumed ones written there.
#pragma once

#include <array>

#include "recap/dynamics/model.h"

namespace recap::dynamics {

Model PaperSimulationModel();
Model PaperExperimentModel();
// Initial joint angles [rad] of each arm (MODEL.md 7.1 / 7.2).
std::array<std::vector<double>, kNumArms> PaperSimulationJointAngles();
std::array<std::vector<double>, kNumArms> PaperExperimentJointAngles();

}  // namespace recap::dynamics
