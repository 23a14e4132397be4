// The parts of the Python module `recap` (module.cc puts them together; docs/python.md).
#pragma once

#include <pybind11/pybind11.h>

#include <string>

#include "recap/planner/scenario_io.h"

namespace recap::python {

namespace py = pybind11;

// A scenario document as Python sees it: recap.Scenario.
struct PyScenario {
  planner::ScenarioDocument doc;
};

// recap.Scenario, recap.simulate, recap.SimulationResult.
void BindScenario(py::module_& m);
// recap.montecarlo, recap.tune, recap.estimate and their results.
void BindStudies(py::module_& m);

// A Scenario argument: a recap.Scenario, or a path to a scenario file.
planner::ScenarioDocument ScenarioArgument(const py::object& scenario);

}  // namespace recap::python
