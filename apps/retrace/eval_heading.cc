#include "apps/retrace/eval_command.h"
namespace retrace::cli {
void AddEvalHeadingCommand(CLI::App&, int*) {}
}  // namespace retrace::cli
