#pragma once

#include <CLI/CLI.hpp>

namespace retrace::cli {

// `retrace features IMAGE`: detect and describe one image; print counts and
// timings, optionally draw the keypoints and write them as JSON.
void AddFeaturesCommand(CLI::App& app, int* exit_code);

}  // namespace retrace::cli
