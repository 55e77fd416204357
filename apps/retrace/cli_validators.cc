#include "apps/retrace/cli_validators.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>

#include <fmt/format.h>

namespace retrace::cli {
namespace {

// The whole of `text` as a finite number; an empty message when it is one
// and `accept` takes it, else what is wrong.
CLI::Validator NumberCheck(const std::string& wanted, std::function<bool(double)> accept) {
  return CLI::Validator(
      [wanted, accept](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const double value = std::strtod(text.c_str(), &end);
        const bool whole = end != text.c_str() && *end == '\0';
        if (!whole || errno == ERANGE || !std::isfinite(value) || !accept(value)) {
          return "must be " + wanted + ", not '" + text + "'";
        }
        return std::string();
      },
      wanted);
}

}  // namespace

CLI::Validator FiniteIn(double low, double high) {
  return NumberCheck(fmt::format("a number from {:g} to {:g}", low, high),
                     [low, high](double v) { return v >= low && v <= high; });
}

CLI::Validator Positive() {
  return NumberCheck("a number above 0", [](double v) { return v > 0; });
}

CLI::Validator NonNegative() {
  return NumberCheck("a number, 0 or more", [](double v) { return v >= 0; });
}

}  // namespace retrace::cli
