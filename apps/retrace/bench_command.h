#pragma once

#include <CLI/CLI.hpp>

namespace retrace::cli {

// `retrace bench features`: whole-kernel timings of the feature engine next
// to OpenCV's ORB and BFMatcher on the same input, in the same run.
void AddBenchCommand(CLI::App& app, int* exit_code);

// `retrace bench localize`: window and global localization along a real
// route (bench_localize.cc).
void AddBenchLocalizeCommand(CLI::App& bench, int* exit_code);
// `retrace bench repeat` (bench_repeat.cc).
void AddBenchRepeatCommand(CLI::App& bench, int* exit_code);

}  // namespace retrace::cli
