#pragma once

// Repeat options that more than one command offers, spelt the same way.

#include <CLI/CLI.hpp>

#include "retrace/repeat/repeat_engine.h"

namespace retrace::cli {

// --steering: RepeatOptions::steering by name.
CLI::Option* AddSteeringOption(CLI::App* cmd, SteeringMatches* steering);

}  // namespace retrace::cli
