#pragma once

#include <CLI/CLI.hpp>

namespace retrace::cli {

// `retrace teach`: record a route from a folder of images (or a video) and
// a telemetry CSV (teach_command.cc).
void AddTeachCommand(CLI::App& app, int* exit_code);
// `retrace repeat`: replay a recorded flight through the repeat engine
// (repeat_command.cc).
void AddRepeatCommand(CLI::App& app, int* exit_code);
// `retrace inspect`: summarise a route file (inspect_command.cc).
void AddInspectCommand(CLI::App& app, int* exit_code);

}  // namespace retrace::cli
