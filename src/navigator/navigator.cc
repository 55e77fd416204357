#include "retrace/navigator/navigator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>

#include "retrace/core/angles.h"
#include "retrace/navigator/navigator_options.h"
#include "retrace/route/route_store.h"

namespace retrace {
namespace {

using Clock = std::chrono::steady_clock;

std::string NotWhile(const char* action, NavigatorMode mode) {
  return std::string("cannot ") + action + " while " + NavigatorModeName(mode) + "; stop first";
}

void CopyTeachStep(const TeachStep& step, FrameResult* result) {
  result->status = step.status;
  result->keyframe_added = step.keyframe_added;
  result->keyframe_index = step.keyframe_index;
  result->keyframe_reason = step.reason;
  result->features = step.features;
  result->match_fraction = step.match_fraction;
  result->difference_rate = step.difference_rate;
}

void CopyRepeatStep(RepeatStep&& step, FrameResult* result) {
  result->status = std::move(step.status);
  result->state = step.state;
  result->segment = step.segment;
  result->relocalized = step.relocalized;
  result->candidates = std::move(step.candidates);
  result->scores = std::move(step.scores);
  result->entropy = step.entropy;
  result->start_matches = step.start_matches.after_ransac;
  result->end_matches = step.end_matches.after_ransac;
  result->size_ratio = step.size_ratio;
  result->expansion = step.expansion;
  result->matched_points = std::move(step.matched_points);
  result->keyframe_points = std::move(step.keyframe_points);
  result->desired_heading_deg = step.desired_heading_deg;
  result->desired_height_m = step.desired_height_m;
  result->forward_speed_mps = step.forward_speed_mps;
  result->hovering_climb = step.hovering_climb;
  result->odometer_fix_keyframe = step.odometer.fix_keyframe;
  result->odometer_flown_s = step.odometer.flown_s;
  result->odometer_taught_to_end_s = step.odometer.taught_to_end_s;
  if (step.lateral.valid) {
    if (step.lateral.cue == LateralCue::kGroundPlane) result->lateral_offset_m = step.lateral.offset_m;
    if (step.lateral.cue == LateralCue::kEpipole) result->lateral_offset_ratio = step.lateral.offset_ratio;
  }
  result->lateral_speed_mps = step.lateral_speed_mps;
  result->lateral_refusal = LateralRefusalName(step.lateral.refusal);
  result->heading_bias_deg = step.heading_bias_deg;
  result->height_bias_m = step.height_bias_m;
  result->visual_heading_correction_deg = step.control.visual_heading_correction_deg;
  result->visual_height_correction_m = step.control.visual_height_correction_m;
  result->heading_source = HeadingSourceName(step.heading_source);
  result->heading_cue_keyframe = step.heading_cue.keyframe;
  result->heading_cue_deg = step.heading_cue.correction_deg;
  result->heading_cue_score = step.heading_cue.score;
  result->heading_cue_confident = step.heading_cue.confident;
  result->heading_cue_milliseconds = step.heading_milliseconds;
  result->exposure_gain = step.exposure_gain;
  result->equalized = step.equalized;
}

// The camera size a route records for frames of `frame` size: the same,
// or scaled down (aspect kept) to what a route can store.
cv::Size RouteCameraSize(cv::Size frame) {
  const int side = std::max(frame.width, frame.height);
  if (side <= kMaxRouteImageSide) return frame;
  const double scale = static_cast<double>(kMaxRouteImageSide) / side;
  return {std::clamp(static_cast<int>(std::lround(frame.width * scale)), 1, kMaxRouteImageSide),
          std::clamp(static_cast<int>(std::lround(frame.height * scale)), 1, kMaxRouteImageSide)};
}

}  // namespace

const char* NavigatorModeName(NavigatorMode mode) {
  switch (mode) {
    case NavigatorMode::kIdle: return "idle";
    case NavigatorMode::kTeaching: return "teaching";
    case NavigatorMode::kRepeating: return "repeating";
  }
  return "unknown";
}

Status NavigatorOptions::Check() const {
  Status status = teach.Check();
  if (status.ok()) status = repeat.Check();
  if (status.ok()) status = load.Check();
  if (status.ok()) status = gains.Check();
  if (status.ok()) status = ground_velocity.Check();
  if (status.ok()) status = frames.Check();
  if (!status.ok()) return status.WithContext("navigator");
  if (!(max_telemetry_age_s > 0)) {
    return Status::InvalidArgument("navigator: max_telemetry_age must be > 0 s, got " +
                                   std::to_string(max_telemetry_age_s));
  }
  if (!(hover_when_lost_s > 0 && hover_when_lost_s <= 3600)) {
    return Status::InvalidArgument("navigator: hover_when_lost_s must be in (0, 3600] s, got " +
                                   std::to_string(hover_when_lost_s));
  }
  return Status::Ok();
}

// Plausibility bounds. A heading is any angle (it is wrapped), but beyond
// ten turns it is a corrupt reading, not an angle; altitudes beyond 10 km
// either way are no small drone's; stamps beyond 1e10 s (the year 2286) or
// negative beyond that are not times.
constexpr double kMaxHeadingMagnitudeDeg = 3600;
constexpr double kMaxAltitudeMagnitudeM = 10000;
constexpr double kMaxStampS = 1e10;

// The newest heading, altitude and ground speed with their stamps, behind a
// lock of their own so that sensor callbacks never wait behind a frame.
class TelemetryLatch {
 public:
  explicit TelemetryLatch(double max_age_s) : max_age_s_(max_age_s) {}
  void SetHeading(double heading_deg, double stamp_s) {
    std::lock_guard lock(mutex_);
    heading_ = {heading_deg, stamp_s};
  }
  void SetAltitude(double altitude_m, double stamp_s) {
    std::lock_guard lock(mutex_);
    altitude_ = {altitude_m, stamp_s};
  }
  void SetGroundVelocity(double forward_mps, double lateral_mps, double stamp_s) {
    std::lock_guard lock(mutex_);
    ground_speed_ = {forward_mps, stamp_s};
    ground_lateral_ = {lateral_mps, stamp_s};
  }
  // The telemetry for a frame taken at stamp_s, or why there is none. The
  // heading comes back wrapped into [0, 360).
  Status At(double stamp_s, Telemetry* telemetry) const {
    std::lock_guard lock(mutex_);
    Status status = CheckReading("heading", heading_, stamp_s, kMaxHeadingMagnitudeDeg);
    if (status.ok()) status = CheckReading("altitude", altitude_, stamp_s, kMaxAltitudeMagnitudeM);
    *telemetry = {stamp_s, status.ok() ? WrapDegrees360(heading_.value) : heading_.value, altitude_.value};
    // Optional: what is missing, stale or absurd is left unknown.
    if (CheckReading("ground speed", ground_speed_, stamp_s, kMaxGroundSpeedMps).ok()) {
      telemetry->forward_speed_mps = ground_speed_.value;
    }
    if (CheckReading("sideways ground speed", ground_lateral_, stamp_s, kMaxGroundSpeedMps).ok()) {
      telemetry->lateral_speed_mps = ground_lateral_.value;
    }
    return status;
  }

 private:
  struct Reading {
    double value = 0;
    double stamp = -1;  // < 0: none yet
  };
  Status CheckReading(const char* what, const Reading& reading, double stamp_s, double max_magnitude) const {
    if (reading.stamp < 0) return Status::FailedPrecondition(std::string("no ") + what + " received yet");
    if (!std::isfinite(reading.stamp) || std::abs(reading.stamp) > kMaxStampS) {
      return Status::InvalidArgument(std::string("the ") + what + "'s stamp (" + std::to_string(reading.stamp) +
                                     " s) is not a time");
    }
    const double age = std::abs(stamp_s - reading.stamp);
    if (!(age <= max_age_s_)) {
      return Status::FailedPrecondition(std::string("the last ") + what + " is " + std::to_string(age) +
                                        " s away from the frame");
    }
    if (!std::isfinite(reading.value)) {
      return Status::InvalidArgument(std::string("the ") + what + " is not a finite number");
    }
    if (std::abs(reading.value) > max_magnitude) {
      return Status::InvalidArgument(std::string("the ") + what + " reads " + std::to_string(reading.value) +
                                     ", beyond +-" + std::to_string(static_cast<int>(max_magnitude)) +
                                     ": a broken sensor, not a reading");
    }
    return Status::Ok();
  }
  double max_age_s_;
  mutable std::mutex mutex_;
  Reading heading_, altitude_, ground_speed_, ground_lateral_;
};

// What one teach or one repeat prepares its frames with. Preparing a frame
// (bringing it to the route's size, exposure, feature extraction) is the
// costly part of it: 0.2 s for a 4095x1024 frame against a few ms for the
// rest. It runs outside the navigator's lock, so that a service waits at
// most for the rest (issue 20: no service call waits more than 100 ms
// behind frame processing). A session replaced meanwhile (a stop, a new
// start) makes the frame it prepared stale; that frame is dropped.
struct FrameSession {
  explicit FrameSession(const FrameNormalizerOptions& frames) : normalizer(frames) {}
  FrameNormalizer normalizer;
  TeachFramePreparer teach;
  RepeatFramePreparer repeat;
  TeachFrame teach_frame;  // the preparers' output, buffers kept from frame to frame
  RepeatFrame repeat_frame;
};

// What a frame was admitted with, taken under the lock.
struct FramePlan {
  std::shared_ptr<FrameSession> session;
  NavigatorMode mode = NavigatorMode::kIdle;
  Telemetry telemetry;
  cv::Size size;  // the route's camera size, or the first taught frame's
  ExposureReference exposure_reference;
  bool telemetry_ok = false;  // `telemetry` is the frame's: fresh, finite, plausible
  bool prepare = true;        // false: the repeat is finished and looks at no frame
  bool make_cue = false;      // the repeat will likely read the frame's heading cue
};

struct Navigator::Impl {
  explicit Impl(const NavigatorOptions& o)
      : options(o), latest(o.max_telemetry_age_s), ground_loop(o.ground_velocity) {}

  NavigatorOptions options;
  TelemetryLatch latest;
  // Frames one at a time, in order; taken before `mutex`, never by a service.
  std::mutex frame_mutex;
  // Held for every mode change and for the part of a frame that reads or
  // changes the recorder or engine, never for a frame's preparation.
  mutable std::mutex mutex;
  NavigatorMode mode = NavigatorMode::kIdle;
  std::shared_ptr<FrameSession> session;    // the teach's or repeat's; null when idle
  std::unique_ptr<TeachRecorder> recorder;  // a new one per teach
  RepeatEngine engine;
  GroundVelocityLoop ground_loop;  // the repeat's set-points, held over the ground
  RepeatRouteSummary route;
  int teach_width = 0, teach_height = 0;  // the first taught frame's size
  double last_frame_stamp = -1;
  double lost_since_stamp = -1;  // the first frame of the repeat's current lost stretch; -1: tracking

  bool Admit(cv::Size image_size, double stamp_s, FrameResult* result, FramePlan* plan);
  static bool Prepare(const cv::Mat& image, const FramePlan& plan, FrameResult* result);
  void Complete(const FramePlan& plan, FrameResult* result);
  bool Stale(const FramePlan& plan, FrameResult* result) const;
  void Teach(const FramePlan& plan, TeachStep decided, FrameResult* result);
  void Repeat(const FramePlan& plan, FrameResult* result);
  void Hover(const FramePlan& plan, FrameResult* result);
};

Navigator::Navigator() : Navigator(NavigatorOptions{}) {}
Navigator::Navigator(const NavigatorOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Navigator::~Navigator() = default;

Status Navigator::Check() const { return impl_->options.Check(); }

NavigatorMode Navigator::mode() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->mode;
}

std::optional<RepeatRouteSummary> Navigator::repeat_route() const {
  std::lock_guard lock(impl_->mutex);
  if (impl_->mode != NavigatorMode::kRepeating) return std::nullopt;
  return impl_->route;
}

Status Navigator::StartTeach(const std::string& route_path, bool overwrite,
                             const std::map<std::string, std::string>& metadata) {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != NavigatorMode::kIdle) return Status::FailedPrecondition(NotWhile("start teaching", impl.mode));
  if (route_path.empty()) return Status::InvalidArgument("no route file given");
  Status status = impl.options.Check();
  if (!status.ok()) return status;
  RouteInfo info;
  info.metadata = metadata;
  auto recorder = std::make_unique<TeachRecorder>();
  TeachOptions teach = impl.options.teach;
  teach.index = impl.options.repeat.index;              // stored with the route: the one its repeats will use
  teach.heading_cue = impl.options.repeat.heading.cue;  // likewise the heading cue
  status = recorder->Start(route_path, teach, info, overwrite);
  if (!status.ok()) return status;
  impl.recorder = std::move(recorder);
  impl.session = std::make_shared<FrameSession>(impl.options.frames);
  impl.session->teach = TeachFramePreparer(teach);
  impl.teach_width = impl.teach_height = 0;
  impl.last_frame_stamp = -1;
  impl.mode = NavigatorMode::kTeaching;
  return Status::Ok();
}

Status Navigator::StopTeach(TeachTotals* totals) {
  Impl& impl = *impl_;
  std::unique_ptr<TeachRecorder> recorder;
  {
    std::lock_guard lock(impl.mutex);
    if (impl.mode != NavigatorMode::kTeaching) {
      return Status::FailedPrecondition(std::string("not teaching (") + NavigatorModeName(impl.mode) + ")");
    }
    impl.mode = NavigatorMode::kIdle;
    impl.session.reset();
    recorder = std::move(impl.recorder);
  }
  // Outside the lock: building the route's index takes seconds on a long
  // route, and nothing else touches this recorder any more.
  const Status status = recorder->Finish();
  if (totals != nullptr) *totals = {recorder->frames(), recorder->keyframes()};
  return status;
}

Status Navigator::StartRepeat(const std::string& route_path, std::optional<int> start_segment) {
  Impl& impl = *impl_;
  {
    std::lock_guard lock(impl.mutex);
    if (impl.mode != NavigatorMode::kIdle) return Status::FailedPrecondition(NotWhile("start repeating", impl.mode));
  }
  if (route_path.empty()) return Status::InvalidArgument("no route file given");
  Status status = impl.options.Check();
  if (!status.ok()) return status;
  LoadedRoute loaded;
  RepeatEngine engine;
  RouteLoadOptions load = impl.options.load;
  load.index = impl.options.repeat.index;  // the index the engine will use
  status = LoadRoute(route_path, &loaded, load);
  if (!status.ok()) return status;
  RepeatRouteSummary route;
  route.keyframes = loaded.keyframes.size();
  route.segments = loaded.keyframes.segment_count();
  route.image_width = loaded.info.image_width;
  route.image_height = loaded.info.image_height;
  route.start_heading_deg = loaded.meta.front().heading_deg;
  route.start_altitude_m = loaded.meta.front().altitude_m;
  route.end_heading_deg = loaded.meta.back().heading_deg;
  route.end_altitude_m = loaded.meta.back().altitude_m;
  status = engine.Load(std::move(loaded), impl.options.repeat);
  if (status.ok()) status = engine.Start(start_segment);
  if (!status.ok()) return status;
  std::lock_guard lock(impl.mutex);
  // A teach may have started while the route loaded.
  if (impl.mode != NavigatorMode::kIdle) return Status::FailedPrecondition(NotWhile("start repeating", impl.mode));
  impl.session = std::make_shared<FrameSession>(impl.options.frames);
  impl.session->repeat = engine.MakeFramePreparer();
  impl.engine = std::move(engine);
  impl.ground_loop.Reset();
  impl.route = route;
  impl.last_frame_stamp = -1;
  impl.lost_since_stamp = -1;
  impl.mode = NavigatorMode::kRepeating;
  return Status::Ok();
}

Status Navigator::StopRepeat() {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != NavigatorMode::kRepeating) {
    return Status::FailedPrecondition(std::string("not repeating (") + NavigatorModeName(impl.mode) + ")");
  }
  impl.mode = NavigatorMode::kIdle;
  impl.session.reset();
  impl.engine = RepeatEngine();  // frees the route's features
  return Status::Ok();
}

Status Navigator::Relocalize() {
  Impl& impl = *impl_;
  std::lock_guard lock(impl.mutex);
  if (impl.mode != NavigatorMode::kRepeating) {
    return Status::FailedPrecondition(std::string("relocalize needs a repeat running (") +
                                      NavigatorModeName(impl.mode) + ")");
  }
  impl.engine.Relocalize();
  return Status::Ok();
}

void Navigator::OnHeading(double heading_deg, double stamp_s) { impl_->latest.SetHeading(heading_deg, stamp_s); }
void Navigator::OnAltitude(double altitude_m, double stamp_s) { impl_->latest.SetAltitude(altitude_m, stamp_s); }
void Navigator::OnGroundVelocity(double forward_mps, double lateral_mps, double stamp_s) {
  impl_->latest.SetGroundVelocity(forward_mps, lateral_mps, stamp_s);
}
void Navigator::OnTelemetry(const Telemetry& telemetry) {
  impl_->latest.SetHeading(telemetry.heading_deg, telemetry.timestamp);
  impl_->latest.SetAltitude(telemetry.altitude_m, telemetry.timestamp);
  if (std::isfinite(telemetry.forward_speed_mps) || std::isfinite(telemetry.lateral_speed_mps)) {
    impl_->latest.SetGroundVelocity(telemetry.forward_speed_mps, telemetry.lateral_speed_mps, telemetry.timestamp);
  }
}

FrameResult Navigator::OnFrame(const cv::Mat& image, double stamp_s) {
  const auto start = Clock::now();
  Impl& impl = *impl_;
  std::lock_guard frames(impl.frame_mutex);
  FrameResult result;
  FramePlan plan;
  if (impl.Admit(image.size(), stamp_s, &result, &plan) && Impl::Prepare(image, plan, &result)) {
    impl.Complete(plan, &result);
  }
  if (!result.status.ok()) impl.Hover(plan, &result);
  result.milliseconds = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return result;
}

// Under the lock: whether the frame is to be used now, and with what.
bool Navigator::Impl::Admit(cv::Size image_size, double stamp_s, FrameResult* result, FramePlan* plan) {
  std::lock_guard lock(mutex);
  result->mode = mode;
  if (mode == NavigatorMode::kIdle) return false;
  result->has_command = mode == NavigatorMode::kRepeating;  // hover unless the engine says otherwise
  if (mode == NavigatorMode::kRepeating) {                  // where it was, for a frame that is refused
    result->state = engine.state();
    result->segment = engine.segment();
  }
  if (!std::isfinite(stamp_s) || std::abs(stamp_s) > kMaxStampS) {
    result->status =
        Status::InvalidArgument("the frame's stamp (" + std::to_string(stamp_s) + " s) is not a time; frame dropped");
    return false;
  }
  if (stamp_s <= last_frame_stamp) {
    result->status = Status::InvalidArgument("frame stamps must increase (" + std::to_string(stamp_s) + " after " +
                                             std::to_string(last_frame_stamp) + "); frame dropped");
    return false;
  }
  result->status = latest.At(stamp_s, &plan->telemetry);
  if (!result->status.ok()) return false;
  plan->telemetry_ok = true;
  // Only a frame with telemetry of its time moves the clock on: one with
  // a forged or broken stamp far ahead must not block every frame after it.
  last_frame_stamp = stamp_s;
  plan->session = session;
  plan->mode = mode;
  if (mode == NavigatorMode::kTeaching) {
    // A route has one camera size, the first frame's: later frames of
    // another size are brought to it like repeat frames are.
    plan->size = teach_width == 0 ? RouteCameraSize(image_size) : cv::Size(teach_width, teach_height);
  } else {
    plan->size = {route.image_width, route.image_height};
    plan->exposure_reference = engine.exposure_reference();
    plan->prepare = engine.wants_frames();
    plan->make_cue = engine.expects_heading_cue();
  }
  return true;
}

// Outside the lock: only the session's own buffers are touched.
bool Navigator::Impl::Prepare(const cv::Mat& image, const FramePlan& plan, FrameResult* result) {
  FrameSession& session = *plan.session;
  result->status = session.normalizer.Normalize(image, plan.size.width, plan.size.height, &result->frame);
  if (!result->status.ok()) return false;
  if (plan.mode == NavigatorMode::kTeaching) {
    session.teach.Prepare(result->frame, &session.teach_frame);
  } else if (plan.prepare) {
    session.repeat.Prepare(result->frame, plan.exposure_reference, plan.make_cue, &session.repeat_frame);
  }
  return true;
}

// Under the lock again: the recorder or the engine takes the frame, unless
// the teach or repeat it was prepared for has ended meanwhile. A frame the
// recorder keeps has its keyframe parts (thumbnail, heading cue) made
// outside the lock as well.
void Navigator::Impl::Complete(const FramePlan& plan, FrameResult* result) {
  std::unique_lock lock(mutex);
  if (Stale(plan, result)) return;
  if (mode == NavigatorMode::kRepeating) {
    Repeat(plan, result);
    return;
  }
  FrameSession& prepared = *plan.session;
  TeachStep decided = recorder->Decide(prepared.teach_frame, plan.telemetry);
  if (decided.status.ok() && *decided.reason != '\0') {
    lock.unlock();
    prepared.teach.PrepareKeyframe(&prepared.teach_frame);
    lock.lock();
    if (Stale(plan, result)) return;
  }
  Teach(plan, std::move(decided), result);
}

bool Navigator::Impl::Stale(const FramePlan& plan, FrameResult* result) const {
  if (session == plan.session) return false;
  result->mode = mode;
  result->has_command = mode == NavigatorMode::kRepeating;
  result->status = Status::FailedPrecondition(std::string("the navigator stopped ") +
                                              (plan.mode == NavigatorMode::kTeaching ? "teaching" : "repeating") +
                                              " while this frame was prepared; frame dropped");
  return true;
}

void Navigator::Impl::Teach(const FramePlan& plan, TeachStep decided, FrameResult* result) {
  const TeachStep step = recorder->Record(plan.session->teach_frame, plan.telemetry, std::move(decided));
  CopyTeachStep(step, result);
  if (step.status.ok() && teach_width == 0) {
    teach_width = result->frame.cols;
    teach_height = result->frame.rows;
  }
  result->keyframes = recorder->keyframes();
}

void Navigator::Impl::Repeat(const FramePlan& plan, FrameResult* result) {
  RepeatStep step = engine.Step(plan.session->repeat_frame, plan.telemetry);
  CopyRepeatStep(std::move(step), result);
  result->keyframes_in_memory = engine.route().keyframes.resident();
  if (!result->status.ok()) return;
  const bool lost = result->state != RepeatState::kTracking && result->state != RepeatState::kFinished;
  if (!lost) {
    lost_since_stamp = -1;
  } else if (lost_since_stamp < 0) {
    lost_since_stamp = plan.telemetry.timestamp;
  }
  result->lost_for_s = lost ? plan.telemetry.timestamp - lost_since_stamp : 0;
  result->hovering_lost = result->lost_for_s > options.hover_when_lost_s;
  // Hovering lost, it still turns to the heading and holds the height the
  // engine asks for (the taught ones, or the whole-image cue's): a vehicle
  // lost half-way through a turn on the spot then faces where the route
  // does, the view the search needs. It does not move over the ground.
  const bool move = !result->hovering_lost;
  result->command =
      ToVelocityCommand(result->desired_heading_deg, result->desired_height_m, move ? result->forward_speed_mps : 0,
                        plan.telemetry, options.gains, move ? result->lateral_speed_mps : 0);
  // Hovering, the loop holds the vehicle still over the ground (Hover()).
  result->ground_velocity = ground_loop.Correct(plan.telemetry, &result->command);
}

// A frame that cannot be used is a hover. Zero is a hover through the air,
// where a wind carries the vehicle off (1 m/s in the simulator's wind
// scenario: as fast as it flies); with the frame's heading and ground
// velocity the loop holds it still over the ground instead.
void Navigator::Impl::Hover(const FramePlan& plan, FrameResult* result) {
  result->command = {};
  result->ground_velocity = {};
  if (!result->has_command || !plan.telemetry_ok) return;
  std::lock_guard lock(mutex);
  if (mode != NavigatorMode::kRepeating || session != plan.session) return;
  result->ground_velocity = ground_loop.Correct(plan.telemetry, &result->command);
}

}  // namespace retrace
