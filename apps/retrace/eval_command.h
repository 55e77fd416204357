#pragma once

#include <CLI/CLI.hpp>

namespace retrace::cli {

// `retrace eval localize` and `retrace eval heading`: measure localization
// and heading registration on folders of real images (../shared/data).
void AddEvalCommand(CLI::App& app, int* exit_code);

// The two subcommands, each in its own file.
void AddEvalLocalizeCommand(CLI::App& eval, int* exit_code);
void AddEvalHeadingCommand(CLI::App& eval, int* exit_code);

}  // namespace retrace::cli
