// The Python module `recap` (docs/python.md): scenarios, simulations, studies, tuning and
// estimation, with results as dicts and numpy arrays that hold what the CLI's files hold.
#include <glog/logging.h>
#include <pybind11/pybind11.h>

#include <exception>

#include "bindings.h"
#include "recap/common/version.h"
#include "recap/planner/run_io.h"
#include "recap/planner/scenario_io.h"

namespace recap::python {
namespace {

// As cli/main.cc: Ceres's glog would otherwise print to stderr or write files into /tmp.
void QuietLibraryLogging() {
  if (google::IsGoogleLoggingInitialized()) return;
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = google::GLOG_FATAL;
  google::InitGoogleLogging("recap");
}

}  // namespace
}  // namespace recap::python

PYBIND11_MODULE(recap, m) {
  namespace py = pybind11;
  using namespace recap::python;
  QuietLibraryLogging();
  m.doc() = R"doc(recap: capture of a spinning object by a free-floating dual-arm space robot
through repeated impacts (Nagaoka, Kameoka and Yoshida, Front. Robot. AI 5:115, 2018).

    import recap
    s = recap.Scenario.load("scenarios/paper-simulation.toml")
    s.set("control.theta_h_deg", 30)
    r = recap.simulate(s, output="full")
    r.summary["capture_time_s"], r.timeseries["target_spin_deg_s"]

See docs/python.md.)doc";
  m.attr("__version__") = recap::common::RecapVersion();

  // recap.InputError: a bad scenario, study or other input file, key or value, every
  // common::ParseError (the CLI's exit status 2).
  static py::exception<recap::common::ParseError> input_error(m, "InputError",
                                                                PyExc_ValueError);
  input_error.doc() =
      "A bad scenario or study: the message names the source, line, column, key, value and "
      "what is allowed. Attributes: key, source, line, column.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const recap::common::ParseError& e) {
      py::object error = py::handle(input_error.ptr())(py::str(e.what()));
      error.attr("key") = e.key();
      error.attr("source") = e.source();
      error.attr("line") = e.line();
      error.attr("column") = e.column();
      PyErr_SetObject(input_error.ptr(), error.ptr());
    }
  });

  BindScenario(m);
  BindStudies(m);
}
