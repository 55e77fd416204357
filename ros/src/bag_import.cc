#include "retrace_ros/bag_import.h"

namespace retrace::ros_adapter {

BagImportResult ImportBag(const BagImportOptions& options, Navigator* navigator,
                          const std::function<void(int, int)>& progress) {
  BagImportResult result;
  BagReadCallbacks callbacks;
  auto skip = [&result](const std::string& reason) {
    ++result.skipped;
    if (result.first_skip_reason.empty()) result.first_skip_reason = reason;
  };
  callbacks.skip = skip;
  callbacks.progress = [&](int done, int total) {
    result.frames = done;
    if (progress) progress(done, total);
  };
  callbacks.frame = [&](const BagFrame& frame) {
    navigator->OnTelemetry({frame.time_s, frame.heading_deg, frame.altitude_m});
    const FrameResult step = navigator->OnFrame(frame.grey, frame.time_s);
    if (step.status.ok()) {
      ++result.offered;
      return Status::Ok();
    }
    // A failed write (disk full) ends the import; committed keyframes stay.
    if (step.status.code() == StatusCode::kIoError) return step.status;
    skip(step.status.message());
    return Status::Ok();
  };
  result.status = ReadBagFrames(options, callbacks);
  return result;
}

}  // namespace retrace::ros_adapter
