// Building a route from a recorded ROS flight (`retrace teach --bag`).
// ROS-free, so that the CLI needs no ROS include.
#pragma once

#include <functional>
#include <string>

#include "retrace/core/status.h"
#include "retrace/navigator/navigator.h"
#include "retrace_ros/bag_reader.h"

namespace retrace::ros_adapter {

struct BagImportResult {
  Status status;
  int frames = 0;   // camera messages in the bag
  int offered = 0;  // given to the navigator and taken
  int skipped = 0;  // no recent telemetry, unreadable image, or refused by the navigator
  std::string first_skip_reason;
};

// Gives each frame of the bag with its telemetry to `navigator`, which the
// caller has put in teach mode (StartTeach) and stops (StopTeach), as a live
// flight would. `progress(done, total)` is called once per camera message.
BagImportResult ImportBag(const BagImportOptions& options, Navigator* navigator,
                          const std::function<void(int, int)>& progress = {});

}  // namespace retrace::ros_adapter
