#include "apps/retrace/repeat_flags.h"

#include "apps/retrace/cli_validators.h"

namespace retrace::cli {

CLI::Option* AddSteeringOption(CLI::App* cmd, SteeringMatches* steering) {
  return AddEnumOption(
      cmd, "--steering", steering,
      {SteeringMatches::kSizeRelation, SteeringMatches::kAnySize, SteeringMatches::kSizeRelationElseAnySize},
      SteeringMatchesName,
      "Repeat: which end-keyframe matches steer and count against lost: the size relation's, every size's, or the "
      "size relation's unless too few (docs/teach_repeat.md)");
}

}  // namespace retrace::cli
