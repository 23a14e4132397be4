// recap.Scenario (a scenario document and its --set overrides) and recap.simulate.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <atomic>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "bindings.h"
#include "convert.h"
#include "recap/planner/run_io.h"
#include "recap/planner/simulator.h"
#include "recap/studies/study.h"
#include "run_without_gil.h"

namespace recap::python {
namespace {

// A Python value in TOML syntax, for ScenarioDocument::Set (the text `--set key=` takes).
std::string TomlValue(const std::string& key, const py::handle& value) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(value)) return py::str(value).cast<std::string>();
  // repr() of a float is its shortest round-trip form, which TOML reads back to the same
  // double; inf and nan are TOML too (and refused by the range check with the key).
  if (py::isinstance<py::float_>(value)) return py::repr(value).cast<std::string>();
  if (py::isinstance<py::str>(value)) return nlohmann::json(value.cast<std::string>()).dump();
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    std::string text = "[";
    for (const py::handle item : value) {
      if (text.size() > 1) text += ", ";
      text += TomlValue(key, item);
    }
    return text + "]";
  }
  // numpy scalars and other numbers
  const py::object number = py::reinterpret_borrow<py::object>(value);
  if (py::hasattr(value, "__index__")) return py::str(py::int_(number)).cast<std::string>();
  if (py::hasattr(value, "__float__")) return py::repr(py::float_(number)).cast<std::string>();
  throw py::type_error(fmt::format("Scenario.set: {}: a {} is not a scenario value (allowed: "
                                   "bool, int, float, str or a list of them)",
                                   key, py::str(py::type::of(value).attr("__name__"))
                                            .cast<std::string>()));
}

struct SimulationResult {
  py::object summary, timeseries, events;
};

// timeseries.csv's cells straight into columns: the values TimeseriesCsv formats, without
// the text (the table is large: 60 columns at 50 Hz and at every event).
class ColumnSink final : public planner::RowSink {
 public:
  ColumnSink(Table* table, size_t rows) : table_(table), rows_(rows) {}
  void Number(double v) override { Cell<double>(v); }
  void Integer(int64_t v) override { Cell<int64_t>(v); }
  void Text(const std::string& v) override { Cell<std::string>(v); }
  void EndRow() {
    column_ = 0;
    first_row_ = false;
  }

 private:
  template <typename T, typename V>
  void Cell(V&& v) {
    if (first_row_) {
      table_->columns.emplace_back(std::vector<T>());
      std::get<std::vector<T>>(table_->columns.back()).reserve(rows_);
    }
    std::get<std::vector<T>>(table_->columns.at(column_++)).push_back(std::forward<V>(v));
  }
  Table* table_;
  size_t rows_;
  size_t column_ = 0;
  bool first_row_ = true;
};

Table TimeseriesTable(const planner::RunResult& result, const planner::Scenario& scenario) {
  Table table;
  table.names = planner::TimeseriesColumns(scenario);
  ColumnSink sink(&table, result.samples.size());
  for (const planner::Sample& p : result.samples) {
    planner::TimeseriesRow(p, sink);
    sink.EndRow();
  }
  if (!result.samples.empty() && table.columns.size() != table.names.size())
    throw std::logic_error("recap: timeseries rows and columns differ in number");
  table.columns.resize(table.names.size());  // no samples: empty float64 columns
  return table;
}

const std::vector<std::string> kEventsIntegers = {"impact", "arm"};

SimulationResult Simulate(const py::object& scenario_arg, const std::string& output) {
  if (output != "metrics" && output != "full") {
    throw py::value_error(
        fmt::format("simulate: output '{}' is not allowed: 'metrics' or 'full'", output));
  }
  const bool full = output == "full";
  const planner::ScenarioDocument doc = ScenarioArgument(scenario_arg);
  // Built under the GIL: another thread may change a Scenario while this one runs.
  const planner::Scenario scenario = doc.Build();
  const nlohmann::json scenario_json = doc.ToJson();
  struct Work {
    nlohmann::json summary;
    Table timeseries, events;
  };
  std::atomic<bool> cancel{false};
  Work work = RunWithoutGil(
      [&] {
        planner::SimulationOptions options;
        options.record_samples = full;
        options.cancel = &cancel;
        const planner::RunResult result = planner::Simulate(scenario, options);
        Work w;
        w.summary = planner::SummaryJson(result, scenario_json);
        if (full) {
          w.timeseries = TimeseriesTable(result, scenario);
          w.events = ParseCsv(planner::EventsCsv(result), kEventsIntegers);
        }
        return w;
      },
      &cancel);
  SimulationResult r;
  r.summary = JsonToPython(work.summary);
  r.timeseries = full ? py::object(TableToPython(std::move(work.timeseries))) : py::none();
  r.events = full ? py::object(TableToPython(std::move(work.events))) : py::none();
  return r;
}

}  // namespace

planner::ScenarioDocument ScenarioArgument(const py::object& scenario) {
  if (py::isinstance<PyScenario>(scenario)) return scenario.cast<const PyScenario&>().doc;
  if (py::isinstance<py::str>(scenario) || py::hasattr(scenario, "__fspath__")) {
    const std::string path = py::str(py::module_::import("os").attr("fspath")(scenario));
    return planner::ScenarioDocument::FromFile(path);
  }
  throw py::type_error("expected a recap.Scenario or the path of a scenario file");
}

void BindScenario(py::module_& m) {
  py::class_<PyScenario>(m, "Scenario", R"doc(
A scenario file and its overrides (docs/scenarios.md has every key, its unit and range).

    s = recap.Scenario.load("scenarios/paper-simulation.toml")
    s.set("control.theta_h_deg", 30)      # as --set control.theta_h_deg=30
    s.set("target.offset=0.015")          # the --set text itself
    s["control.k_h"]                      # 10.0, in file units (degrees for *_deg keys)

Keys, units, checks and messages are those of `recap simulate --set`: a bad key or value
raises recap.InputError (a ValueError) naming the key, the value and what is allowed, with
the nearest valid key suggested. Cross-key checks wait for simulate() (or check()).
)doc")
      .def_static(
          "load",
          [](const std::string& path) {
            return PyScenario{planner::ScenarioDocument::FromFile(path)};
          },
          py::arg("path"), "Read a scenario file (TOML); raises recap.InputError.")
      .def_static(
          "from_string",
          [](const std::string& text, const std::string& name) {
            return PyScenario{planner::ScenarioDocument::FromString(text, name)};
          },
          py::arg("text"), py::arg("name") = "<string>",
          "A scenario from TOML text; `name` stands for the file in messages.")
      .def_static(
          "from_study",
          [](const std::string& path, int64_t sample) {
            const studies::Study study = studies::Study::FromFile(path);
            if (sample < 0 || sample >= study.samples()) {
              throw py::index_error(fmt::format("sample {} is not a sample of {}: allowed 0 to {}",
                                                sample, path, study.samples() - 1));
            }
            return PyScenario{study.Resolve(sample)};
          },
          py::arg("study"), py::arg("sample"),
          "Sample `sample` of a Monte-Carlo study, as `recap simulate --study S --sample K`.")
      .def(
          "set",
          [](PyScenario& s, const std::string& key, const py::object& value) -> PyScenario& {
            s.doc.Set(key + "=" + TomlValue(key, value));
            return s;
          },
          py::arg("key"), py::arg("value"), py::return_value_policy::reference_internal,
          "Set `key` (e.g. 'control.theta_h_deg', 'chaser.links.mass[2]') to `value` in file "
          "units; returns the scenario. Raises recap.InputError for a bad key or value.")
      .def(
          "set",
          [](PyScenario& s, const std::string& assignment) -> PyScenario& {
            s.doc.Set(assignment);
            return s;
          },
          py::arg("assignment"), py::return_value_policy::reference_internal,
          "Apply one `--set` text, 'key=value' with the value in TOML syntax.")
      .def(
          "get", [](const PyScenario& s, const std::string& key) { return s.doc.GetNumber(key); },
          py::arg("key"), "A numeric key's value in file units (defaults count).")
      .def("__getitem__",
           [](const PyScenario& s, const std::string& key) { return s.doc.GetNumber(key); })
      .def("__setitem__",
           [](PyScenario& s, const std::string& key, const py::object& value) {
             s.doc.Set(key + "=" + TomlValue(key, value));
           })
      .def(
          "check", [](const PyScenario& s) { (void)s.doc.Build(); },
          "Check every key and the whole scenario now (as simulate() does); raises "
          "recap.InputError.")
      .def(
          "copy", [](const PyScenario& s) { return PyScenario{s.doc}; }, "An independent copy.")
      .def("__copy__", [](const PyScenario& s) { return PyScenario{s.doc}; })
      .def("__deepcopy__", [](const PyScenario& s, py::dict) { return PyScenario{s.doc}; })
      .def(
          "to_toml", [](const PyScenario& s) { return s.doc.ToToml(); },
          "The resolved scenario (defaults filled in) as TOML, loadable as a file.")
      .def(
          "to_dict", [](const PyScenario& s) { return JsonToPython(s.doc.ToJson()); },
          "The resolved scenario as a dict: summary['scenario'] of a run.")
      .def_property_readonly(
          "hash", [](const PyScenario& s) { return s.doc.Hash(); },
          "16 hex digits; changes whenever a resolved value changes.")
      .def_property_readonly(
          "source", [](const PyScenario& s) { return s.doc.source_name(); },
          "The file (or name) the scenario came from.")
      .def("__repr__", [](const PyScenario& s) {
        return fmt::format("<recap.Scenario from {}>", s.doc.source_name());
      });

  py::class_<SimulationResult>(m, "SimulationResult", R"doc(
What `recap simulate` writes, in memory:
  summary     dict, the content of summary.json (outcome, capture_time_s, impacts, peaks,
              momentum drift, integrator statistics, wall_time_s, the resolved scenario)
  timeseries  dict {column: numpy array} with the columns of timeseries.csv, units in the
              names (t_s, base_x_m, target_spin_deg_s, ...); None for output="metrics"
  events      dict {column: numpy array} with the columns of events.csv (one row per
              impact); None for output="metrics"
pandas.DataFrame(result.timeseries) gives the table.
)doc")
      .def_readonly("summary", &SimulationResult::summary)
      .def_readonly("timeseries", &SimulationResult::timeseries)
      .def_readonly("events", &SimulationResult::events)
      .def_property_readonly("outcome",
                             [](const SimulationResult& r) { return r.summary["outcome"]; })
      .def_property_readonly(
          "capture_time_s", [](const SimulationResult& r) { return r.summary["capture_time_s"]; },
          "t_c [s], None unless CAPTURED.")
      .def("__repr__", [](const SimulationResult& r) {
        return fmt::format("<recap.SimulationResult {} t_c={}>",
                           py::str(r.summary["outcome"]).cast<std::string>(),
                           py::repr(r.summary["capture_time_s"]).cast<std::string>());
      });

  m.def("simulate", &Simulate, py::arg("scenario"), py::arg("output") = "metrics", R"doc(
Run one capture, as `recap simulate` does, and return a recap.SimulationResult.

  scenario  a recap.Scenario or the path of a scenario file
  output    "metrics": the summary only (no time series is recorded: the fastest, for
            optimisers and loops); "full": also the time series and the events

The numbers are those the CLI writes for the same scenario, to the last bit. The GIL is
released while the simulation runs, so Python threads run simulations in parallel; Ctrl-C
stops the run and raises KeyboardInterrupt. A run that does not capture is a result (its
summary['outcome'] says ESCAPED, TIMEOUT or FAULT), not an exception; a scenario that fails
its checks raises recap.InputError.
)doc");
}

}  // namespace recap::python
