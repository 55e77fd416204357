#include "apps/retrace/repeat_flags.h"

#include <map>
#include <string>

namespace retrace::cli {

CLI::Option* AddSteeringOption(CLI::App* cmd, SteeringMatches* steering) {
  std::map<std::string, SteeringMatches> names;
  for (SteeringMatches choice :
       {SteeringMatches::kSizeRelation, SteeringMatches::kAnySize, SteeringMatches::kSizeRelationElseAnySize}) {
    names.emplace(SteeringMatchesName(choice), choice);
  }
  return cmd
      ->add_option("--steering", *steering,
                   "Repeat: which end-keyframe matches steer and count against lost: the size relation's, every "
                   "size's, or the size relation's unless too few (docs/teach_repeat.md)")
      ->transform(CLI::CheckedTransformer(names))
      ->default_str(SteeringMatchesName(RepeatOptions{}.steering));
}

}  // namespace retrace::cli
