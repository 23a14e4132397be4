// libFuzzer target: observation logs (`recap estimate LOG`). An input that starts with '{' is a
// sidecar (observations.json) given to ApplySidecar; anything else is the CSV log given to
// ParseObservationCsv. Bad input must surface as std::invalid_argument (exit status 2); any
// other exception, a crash or a sanitizer report is a bug (docs/reliability.md).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "recap/estimation/observations.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace est = recap::estimation;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    if (!text.empty() && text.front() == '{') {
      const nlohmann::json sidecar =
          nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
      if (sidecar.is_discarded()) return 0;
      est::ObservationMeta meta;
      est::ApplySidecar(sidecar, &meta, "fuzz.json");
    } else {
      const est::ObservationLog log = est::ParseObservationCsv(text, "fuzz.csv");
      // The reader's promise: strictly increasing, finite times.
      for (size_t i = 0; i < log.samples.size(); ++i) {
        if (!std::isfinite(log.samples[i].t)) std::abort();
        if (i > 0 && !(log.samples[i].t > log.samples[i - 1].t)) std::abort();
      }
    }
  } catch (const std::invalid_argument&) {
    // Rejected input with a message.
  }
  return 0;
}
