#pragma once

namespace retrace {

// Where the repeat engine is on the route (Algorithm 3). Valid C++17: the
// navigator's report carries it to the ROS adapter.
enum class RepeatState {
  kTracking,      // localized in a window around the current segment
  kRelocalizing,  // localizing over the whole route (start, or lost too long)
  kLost,          // too few matches: flying on the taught heading and height
  kFinished,      // reached the last keyframe: stop
};
// "tracking", "relocalizing", "lost", "finished".
const char* RepeatStateName(RepeatState state);

}  // namespace retrace
