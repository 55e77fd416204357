#pragma once

#include <CLI/CLI.hpp>

namespace retrace::cli {

// `retrace sim teach | repeat | demo` (sim_command.cc).
void AddSimCommand(CLI::App& app, int* exit_code);

}  // namespace retrace::cli
