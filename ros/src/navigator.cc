#include "ros/src/navigator.h"

#include <cmath>
#include <mutex>

#include <opencv2/imgproc.hpp>

#include "retrace/repeat/repeat_engine.h"
#include "retrace/route/teach_recorder.h"

namespace retrace::ros_adapter {

const char* ModeName(Mode mode) {
  switch (mode) {
    case Mode::kIdle: return "idle";
    case Mode::kTeaching: return "teaching";
    case Mode::kRepeating: return "repeating";
  }
  return "unknown";
}

struct Navigator::Impl {
  TeachOptions teach;
  RepeatOptions repeat;
  VelocityGains gains;
  double max_telemetry_age_s = 0.5;
  // `mutex` guards the mode, recorder and engine and is held for a whole
  // frame; telemetry has its own, so the heading and altitude callbacks
  // never wait behind frame processing.
  std::mutex mutex;
  Mode mode = Mode::kIdle;
  TeachRecorder recorder;
  RepeatEngine engine;
  mutable std::mutex telemetry_mutex;  // taken after `mutex`, never before
  double heading_deg = 0, heading_stamp = -1;
  double altitude_m = 0, altitude_stamp = -1;
  double last_frame_stamp = -1;

  Status TelemetryAt(double stamp_s, Telemetry* telemetry) const;
};

Navigator::Navigator(NavigatorOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& impl = *impl_;
  if (options.cruise_speed_mps) impl.repeat.cruise_speed_mps = *options.cruise_speed_mps;
  if (options.eta1) impl.repeat.control.eta1 = *options.eta1;
  if (options.eta2) impl.repeat.control.eta2 = *options.eta2;
  if (options.min_match_fraction) impl.teach.min_match_fraction = *options.min_match_fraction;
  if (options.yaw_gain_per_s) impl.gains.yaw_per_s = *options.yaw_gain_per_s;
  if (options.climb_gain_per_s) impl.gains.climb_per_s = *options.climb_gain_per_s;
  impl.max_telemetry_age_s = options.max_telemetry_age_s;
}

Navigator::~Navigator() = default;

Mode Navigator::mode() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->mode;
}

Status Navigator::Check() const {
  const Impl& impl = *impl_;
  Status status = impl.teach.Check();
  if (status.ok()) status = impl.repeat.Check();
  if (status.ok()) status = impl.gains.Check();
  if (!status.ok()) return status;
  if (!(impl.max_telemetry_age_s > 0)) return Status::InvalidArgument("max_telemetry_age must be > 0 s");
  return Status::Ok();
}

Status Navigator::StartTeach(const std::string& route_path, bool overwrite) {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != Mode::kIdle) {
    return Status::FailedPrecondition(std::string("cannot start teaching while ") + ModeName(impl.mode) +
                                      "; stop first");
  }
  if (route_path.empty()) return Status::InvalidArgument("no route file given (parameter ~route)");
  Status status = Check();
  if (!status.ok()) return status;
  RouteInfo info;
  info.metadata["source"] = "retrace_node";
  status = impl.recorder.Start(route_path, impl.teach, info, overwrite);
  if (status.ok()) impl.mode = Mode::kTeaching;
  return status;
}

Status Navigator::StopTeach() {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != Mode::kTeaching) return Status::FailedPrecondition(std::string("not teaching (") + ModeName(impl.mode) + ")");
  impl.mode = Mode::kIdle;
  return impl.recorder.Finish();
}

Status Navigator::StartRepeat(const std::string& route_path) {
  Impl& impl = *impl_;
  {
    std::lock_guard lock(impl.mutex);
    if (impl.mode != Mode::kIdle) {
      return Status::FailedPrecondition(std::string("cannot start repeating while ") + ModeName(impl.mode) +
                                        "; stop first");
    }
  }
  if (route_path.empty()) return Status::InvalidArgument("no route file given (parameter ~route)");
  Status status = Check();
  if (!status.ok()) return status;
  // Loading a long route and building its index takes a while: done
  // outside the lock so that frames are not held up meanwhile.
  LoadedRoute route;
  RepeatEngine engine;
  status = LoadRoute(route_path, &route);
  if (status.ok()) status = engine.Load(std::move(route), impl.repeat);
  // Global localization on the first frame: the node does not know where
  // along the route the vehicle was put down (Algorithm 3, lines 4-6).
  if (status.ok()) status = engine.Start();
  if (!status.ok()) return status;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != Mode::kIdle) {  // a teach started while the route loaded
    return Status::FailedPrecondition(std::string("cannot start repeating while ") + ModeName(impl.mode) +
                                      "; stop first");
  }
  impl.engine = std::move(engine);
  impl.mode = Mode::kRepeating;
  return Status::Ok();
}

Status Navigator::StopRepeat() {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != Mode::kRepeating) {
    return Status::FailedPrecondition(std::string("not repeating (") + ModeName(impl.mode) + ")");
  }
  impl.mode = Mode::kIdle;
  return Status::Ok();
}

Status Navigator::Relocalize() {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != Mode::kRepeating) {
    return Status::FailedPrecondition(std::string("relocalize needs a repeat running (") + ModeName(impl.mode) + ")");
  }
  impl.engine.Relocalize();
  return Status::Ok();
}

void Navigator::OnHeading(double heading_deg, double stamp_s) {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.telemetry_mutex);
  impl.heading_deg = heading_deg;
  impl.heading_stamp = stamp_s;
}

void Navigator::OnAltitude(double altitude_m, double stamp_s) {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.telemetry_mutex);
  impl.altitude_m = altitude_m;
  impl.altitude_stamp = stamp_s;
}

Status Navigator::Impl::TelemetryAt(double stamp_s, Telemetry* telemetry) const {
  std::lock_guard lock(telemetry_mutex);
  auto check = [&](const char* what, double value, double stamp) {
    if (stamp < 0) return Status::FailedPrecondition(std::string("no ") + what + " received yet");
    if (std::abs(stamp_s - stamp) > max_telemetry_age_s) {
      return Status::FailedPrecondition(std::string("the last ") + what + " is " +
                                        std::to_string(std::abs(stamp_s - stamp)) + " s away from the frame");
    }
    if (!std::isfinite(value)) return Status::InvalidArgument(std::string("the ") + what + " is not a finite number");
    return Status::Ok();
  };
  Status status = check("heading", heading_deg, heading_stamp);
  if (status.ok()) status = check("altitude", altitude_m, altitude_stamp);
  *telemetry = {stamp_s, heading_deg, altitude_m};
  return status;
}

FrameResult Navigator::OnFrame(const cv::Mat& image, double stamp_s) {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  FrameResult result;
  result.mode = impl.mode;
  if (impl.mode == Mode::kIdle) return result;
  result.has_command = impl.mode == Mode::kRepeating;  // hover (zero) unless the step says otherwise
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    result.status = Status::InvalidArgument("the camera frame is not an 8-bit grey or colour image");
    return result;
  }
  if (stamp_s <= impl.last_frame_stamp) {
    result.status = Status::InvalidArgument("frame stamps go backwards (" + std::to_string(stamp_s) + " after " +
                                            std::to_string(impl.last_frame_stamp) + "); frame dropped");
    return result;
  }
  impl.last_frame_stamp = stamp_s;
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  Telemetry telemetry;
  result.status = impl.TelemetryAt(stamp_s, &telemetry);
  if (!result.status.ok()) return result;
  if (impl.mode == Mode::kTeaching) {
    const TeachStep step = impl.recorder.Offer(grey, telemetry);
    result.status = step.status;
    result.keyframes = impl.recorder.keyframes();
    result.keyframe_added = step.keyframe_added;
    result.match_fraction = step.match_fraction;
    return result;
  }
  RepeatStep step = impl.engine.Step(grey, telemetry);
  result.status = step.status;
  const VelocitySetpoint command = ToVelocitySetpoint(step, telemetry, impl.gains);
  result.forward_mps = command.forward_mps;
  result.vertical_mps = command.vertical_mps;
  result.yaw_rate_dps = command.yaw_rate_dps;
  result.state = RepeatStateName(step.state);
  result.segment = step.segment;
  result.candidates = std::move(step.candidates);
  result.scores = std::move(step.scores);
  result.entropy = step.entropy;
  result.matched_points = std::move(step.matched_points);
  result.keyframe_points = std::move(step.keyframe_points);
  return result;
}

}  // namespace retrace::ros_adapter
