#include "apps/retrace/eval_command.h"

namespace retrace::cli {

void AddEvalCommand(CLI::App& app, int* exit_code) {
  CLI::App* eval = app.add_subcommand("eval", "Measure retrace on folders of real images");
  eval->require_subcommand(1);
  AddEvalLocalizeCommand(*eval, exit_code);
  AddEvalHeadingCommand(*eval, exit_code);
}

}  // namespace retrace::cli
