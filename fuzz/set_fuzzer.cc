// libFuzzer target: command-line overrides. Each line of the input is one `--set key=value`
// applied with ScenarioDocument::Set to the paper's simulation scenario, then Build(). Only
// InputError may escape (docs/reliability.md). The base scenario is read once from
// RECAP_SOURCE_DIR/scenarios/paper-simulation.toml.
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>

#include "recap/planner/scenario_io.h"

namespace {

const recap::planner::ScenarioDocument& BaseDocument() {
  static const recap::planner::ScenarioDocument doc =
      recap::planner::ScenarioDocument::FromFile(RECAP_SOURCE_DIR
                                                 "/scenarios/paper-simulation.toml");
  return doc;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using recap::planner::InputError;
  recap::planner::ScenarioDocument doc = BaseDocument();
  std::istringstream lines(std::string(reinterpret_cast<const char*>(data), size));
  try {
    for (std::string line; std::getline(lines, line);) doc.Set(line);
    doc.Build();
    doc.Hash();
  } catch (const InputError&) {
    // Rejected override with a message.
  }
  return 0;
}
