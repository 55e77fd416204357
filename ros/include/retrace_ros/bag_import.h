// Building a route from a recorded ROS flight (`retrace teach --bag`).
// ROS-free, so that the CLI needs no ROS include.
#pragma once

#include <functional>
#include <string>

#include "retrace/core/status.h"
#include "retrace/route/teach_recorder.h"
#include "retrace_ros/bag_reader.h"

namespace retrace::ros_adapter {

struct BagImportResult {
  Status status;
  int frames = 0;   // camera messages in the bag
  int offered = 0;  // given to the recorder and taken
  int skipped = 0;  // no recent telemetry, unreadable image, or refused by the recorder
  std::string first_skip_reason;
};

// Offers each frame of the bag with its telemetry to `recorder`, which the
// caller has Start()ed and Finish()es. `progress(done, total)` is called
// once per camera message.
BagImportResult ImportBag(const BagImportOptions& options, TeachRecorder* recorder,
                          const std::function<void(int, int)>& progress = {});

}  // namespace retrace::ros_adapter
