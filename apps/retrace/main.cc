// retrace: the command-line tool. Each subcommand lives in its own file and
// only uses the public library API.
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/retrace/bench_command.h"
#include "apps/retrace/cli_support.h"
#include "apps/retrace/eval_command.h"
#include "apps/retrace/features_command.h"
#include "apps/retrace/route_commands.h"
#include "apps/retrace/sim_command.h"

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
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
