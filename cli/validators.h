// Range checks for command-line numbers whose messages name the bound in words ("must be
// > 0, got -5") instead of CLI11's built-in ranges, which print DBL_MAX in full.
#ifndef RECAP_CLI_VALIDATORS_H_
#define RECAP_CLI_VALIDATORS_H_

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include <cmath>
#include <string>

namespace recap::cli {

namespace detail {
inline CLI::Validator NumberAbove(double bound, bool strict, const char* name) {
  return CLI::Validator(
      [bound, strict](std::string& text) -> std::string {
        double v = NAN;
        try {
          size_t used = 0;
          v = std::stod(text, &used);
          if (used != text.size()) v = NAN;
        } catch (const std::exception&) {
          v = NAN;
        }
        const bool ok = std::isfinite(v) && (strict ? v > bound : v >= bound);
        if (ok) return {};
        return fmt::format("must be a finite number {} {}, got '{}'", strict ? ">" : ">=",
                           bound, text);
      },
      name);
}
}  // namespace detail

// A finite number > 0.
inline CLI::Validator Positive() { return detail::NumberAbove(0.0, true, "POSITIVE"); }
// A finite number >= 0.
inline CLI::Validator NonNegative() { return detail::NumberAbove(0.0, false, "NONNEGATIVE"); }

}  // namespace recap::cli

#endif  // RECAP_CLI_VALIDATORS_H_
