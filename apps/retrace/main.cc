// retrace: the command-line tool. Each subcommand lives in its own file and
// only uses the public library API.
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "apps/retrace/bench_command.h"
#include "apps/retrace/cli_support.h"
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/eval_command.h"
#include "apps/retrace/features_command.h"
#include "apps/retrace/fly_command.h"
#include "apps/retrace/route_commands.h"
#include "apps/retrace/sim_command.h"
#include "retrace/core/image.h"

int main(int argc, char** argv) {
  CLI::App app{"retrace: visual teach-and-repeat navigation for small drones"};
  app.require_subcommand(1);
  int exit_code = retrace::cli::kExitOk;
  retrace::cli::AddFeaturesCommand(app, &exit_code);
  retrace::cli::AddBenchCommand(app, &exit_code);
  retrace::cli::AddEvalCommand(app, &exit_code);
  retrace::cli::AddTeachCommand(app, &exit_code);
  retrace::cli::AddRepeatCommand(app, &exit_code);
  retrace::cli::AddInspectCommand(app, &exit_code);
  retrace::cli::AddSimCommand(app, &exit_code);
  retrace::cli::AddFlyCommand(app, &exit_code);
  // Lowers the image-bomb limit for a small board; never raises it past
  // the library's kMaxImagePixels.
  double max_megapixels = static_cast<double>(retrace::kMaxImagePixels) / 1e6;
  app.add_option("--max-image-megapixels", max_megapixels,
                 "Refuse an image file whose header declares more pixels than this (checked before decoding)")
      ->check(retrace::cli::FiniteIn(0.01, static_cast<double>(retrace::kMaxImagePixels) / 1e6))
      ->capture_default_str();
  app.parse_complete_callback(
      [&max_megapixels] { retrace::cli::SetMaxImagePixels(static_cast<std::int64_t>(max_megapixels * 1e6)); });
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
