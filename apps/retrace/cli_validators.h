#pragma once

// Number checks for the retrace tool's options. CLI11's PositiveNumber,
// NonNegativeNumber and Range let NaN through (every comparison with it is
// false) and print their bounds in full (1.7976931348623157e+308); these
// refuse NaN and infinity and say in a few words what is wanted.

#include <string>

#include <CLI/CLI.hpp>

namespace retrace::cli {

// A finite number from `low` to `high`, both included.
CLI::Validator FiniteIn(double low, double high);
// A finite number above 0.
CLI::Validator Positive();
// A finite number, 0 or more.
CLI::Validator NonNegative();

}  // namespace retrace::cli
