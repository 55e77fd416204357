#pragma once

// Checks for the retrace tool's options. CLI11's PositiveNumber,
// NonNegativeNumber and Range let NaN through (every comparison with it is
// false) and print their bounds in full (1.7976931348623157e+308); these
// refuse NaN and infinity and say in a few words what is wanted. And one
// way to offer an enum's choices by their names.

#include <initializer_list>
#include <map>
#include <string>

#include <CLI/CLI.hpp>

namespace retrace::cli {

// A finite number from `low` to `high`, both included.
CLI::Validator FiniteIn(double low, double high);
// A finite number above 0.
CLI::Validator Positive();
// A finite number, 0 or more.
CLI::Validator NonNegative();

// `flag` takes one of `choices` by the name `name_of` gives it (the one
// the library prints, so a report's value can be given back); the default
// shown is `*value`'s.
template <class Enum>
CLI::Option* AddEnumOption(CLI::App* cmd, const std::string& flag, Enum* value, std::initializer_list<Enum> choices,
                           const char* (*name_of)(Enum), const std::string& description) {
  std::map<std::string, Enum> names;
  for (Enum choice : choices) names.emplace(name_of(choice), choice);
  return cmd->add_option(flag, *value, description)
      ->transform(CLI::CheckedTransformer(names))
      ->default_str(name_of(*value));
}

}  // namespace retrace::cli
