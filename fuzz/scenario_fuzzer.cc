// libFuzzer target: a scenario file. Any bytes go through ScenarioDocument::FromString and
// Build(); a document that builds must also survive ToToml() -> FromString() -> Build() with
// the same Hash(). The only exception allowed to escape the parser is InputError (bad input,
// reported to the user with exit status 2); anything else, a crash or a sanitizer report is a
// bug. tests/fuzz_corpus/scenario_fuzzer/ holds the seeds; docs/reliability.md runs it.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "recap/planner/scenario_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using recap::planner::InputError;
  using recap::planner::ScenarioDocument;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const ScenarioDocument doc = ScenarioDocument::FromString(text, "fuzz.toml");
    doc.Build();
    // A valid document round-trips through its resolved TOML.
    const ScenarioDocument again = ScenarioDocument::FromString(doc.ToToml(), "resolved.toml");
    again.Build();
    if (again.Hash() != doc.Hash()) std::abort();
  } catch (const InputError&) {
    // Rejected input with a message: the expected outcome for most inputs.
  }
  return 0;
}
