#include "retrace/repeat/repeat_engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/core.hpp>

#include "retrace/core/image.h"
#include "retrace/core/jpeg.h"

namespace retrace {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point since) {
  return std::chrono::duration<double, std::milli>(Clock::now() - since).count();
}

// Mean of current / keyframe size over the matches: < 1 while the vehicle
// is still before the keyframe, 1 at it. The mean, not the median: sizes
// come in coarse steps, and the median of step-rounded ratios sits at 1
// long before the keyframe.
double MeanSizeRatio(const FeatureSet& current, const FeatureSet& keyframe,
                       const std::vector<FilteredMatch>& matches) {
  if (matches.empty()) return 0;
  std::vector<double> ratios;
  ratios.reserve(matches.size());
  for (const FilteredMatch& m : matches) {
    const double reference = keyframe.keypoints[m.reference].size;
    if (reference > 0) ratios.push_back(current.keypoints[m.current].size / reference);
  }
  if (ratios.empty()) return 0;
  double sum = 0;
  for (double r : ratios) sum += r;
  return sum / static_cast<double>(ratios.size());
}

}  // namespace

const char* RepeatStateName(RepeatState state) {
  switch (state) {
    case RepeatState::kTracking: return "tracking";
    case RepeatState::kRelocalizing: return "relocalizing";
    case RepeatState::kLost: return "lost";
    case RepeatState::kFinished: return "finished";
  }
  return "unknown";
}

Status RepeatOptions::Check() const {
  Status status = localizer.Check();
  if (!status.ok()) return status.WithContext("repeat");
  status = sequential_options.Check();
  if (!status.ok()) return status.WithContext("repeat");
  status = index.Check();
  if (!status.ok()) return status.WithContext("repeat");
  status = control.Check();
  if (!status.ok()) return status.WithContext("repeat");
  if (window_radius < 1) return Status::InvalidArgument("repeat: window_radius must be >= 1");
  if (min_matches < 4) return Status::InvalidArgument("repeat: min_matches must be >= 4");
  if (confident_matches < min_matches) {
    return Status::InvalidArgument("repeat: confident_matches must be >= min_matches");
  }
  if (relocalize_after_lost_frames < 1) {
    return Status::InvalidArgument("repeat: relocalize_after_lost_frames must be >= 1");
  }
  if (!(cruise_speed_mps >= min_speed_mps && min_speed_mps >= 0)) {
    return Status::InvalidArgument("repeat: need cruise_speed_mps >= min_speed_mps >= 0");
  }
  if (backtrack_frames < 1) return Status::InvalidArgument("repeat: backtrack_frames must be >= 1");
  if (!(turn_slowdown >= 0)) return Status::InvalidArgument("repeat: turn_slowdown must be >= 0");
  if (!(exposure_tolerance >= 0) || !(max_exposure_gain >= 1)) {
    return Status::InvalidArgument("repeat: exposure_tolerance must be >= 0 and max_exposure_gain >= 1");
  }
  if (reach_min_matches < 1) return Status::InvalidArgument("repeat: reach_min_matches must be >= 1");
  if (!(full_turn_rate_dps >= 0)) return Status::InvalidArgument("repeat: full_turn_rate_dps must be >= 0");
  if (!(turn_target_rate_dps >= 0)) return Status::InvalidArgument("repeat: turn_target_rate_dps must be >= 0");
  if (!(min_turn_speed_factor > 0 && min_turn_speed_factor <= 1)) {
    return Status::InvalidArgument("repeat: min_turn_speed_factor must be in (0, 1]");
  }
  if (!(reach_size_ratio > 0) || reach_frames < 1) {
    return Status::InvalidArgument("repeat: reach_size_ratio must be > 0 and reach_frames >= 1");
  }
  return Status::Ok();
}

Status RouteLoadOptions::Check() const {
  if (cache_keyframes != 0 && cache_keyframes < 4) {
    return Status::InvalidArgument("route loading: cache_keyframes must be 0 (all) or >= 4 (a window), got " +
                                   std::to_string(cache_keyframes));
  }
  return Status::Ok();
}

Status LoadRoute(const std::string& path, LoadedRoute* route, const RouteLoadOptions& options) {
  *route = LoadedRoute{};
  Status status = options.Check();
  if (!status.ok()) return status;
  auto reader = std::make_shared<RouteReader>();
  status = reader->Open(path);
  if (!status.ok()) return status;
  const int count = reader->keyframes();
  if (count < 2) {
    return Status::FailedPrecondition(path + " holds " + std::to_string(count) +
                                      " keyframe(s); a route needs at least 2 to be repeated");
  }
  route->info = reader->info();
  const bool on_demand = options.cache_keyframes > 0 && count > options.cache_keyframes;
  for (int k = 0; k < count; ++k) {
    KeyframeRecord record;
    status = reader->Read(k, &record);
    if (!status.ok()) return status.WithContext(path);
    route->heading_deg.push_back(record.heading_deg);
    route->altitude_m.push_back(record.altitude_m);
    route->timestamp.push_back(record.timestamp);
    double mean = 0;
    cv::Mat thumbnail;
    // A thumbnail that does not decode only costs exposure compensation.
    if (!record.thumbnail_jpeg.empty() && DecodeJpeg(record.thumbnail_jpeg, &thumbnail).ok()) {
      mean = cv::mean(thumbnail)[0];
    }
    route->mean_intensity.push_back(mean);
    if (!on_demand) {
      status = route->keyframes.Add(std::move(record.features));
      if (!status.ok()) return status.WithContext(path);
    }
  }
  if (on_demand) {
    status = route->keyframes.Load(
        count, route->info.image_width, route->info.image_height,
        [reader, path](int k, FeatureSet* features) { return reader->ReadFeatures(k, features).WithContext(path); },
        options.cache_keyframes);
    if (!status.ok()) return status.WithContext(path);
  }
  return Status::Ok();
}

struct RepeatEngine::Impl {
  LoadedRoute route;
  RepeatOptions options;
  KeyframeIndex index;
  std::unique_ptr<SegmentLocalizer> localizer;
  SequentialLocalizer sequential;
  FunnelLaneController controller;
  FeatureExtractor extractor;
  bool loaded = false;
  bool started = false;
  RepeatState state = RepeatState::kRelocalizing;
  int segment = -1;
  int lost_frames = 0;
  int reached_frames = 0;
  int backtrack_votes = 0;
  FeatureSet features;

  int segments() const { return route.keyframes.segment_count(); }

  cv::Mat compensated;
  double route_mean_intensity = 0;  // over the keyframes with a thumbnail; set by Load
  // The frame scaled to the exposure of the keyframe it should look like:
  // the current segment's end, or the route's mean while relocalizing.
  const cv::Mat& CompensateExposure(const cv::Mat& image, double* gain) {
    *gain = 1;
    if (!options.compensate_exposure || route.mean_intensity.size() != route.heading_deg.size()) return image;
    const double reference = segment >= 0 && state != RepeatState::kRelocalizing
                                 ? route.mean_intensity[static_cast<std::size_t>(segment + 1)]
                                 : route_mean_intensity;
    const double mean = cv::mean(image)[0];
    if (!(reference > 0) || !(mean > 0)) return image;
    const double ratio = reference / mean;
    if (std::abs(ratio - 1) <= options.exposure_tolerance) return image;
    *gain = std::clamp(ratio, 1 / options.max_exposure_gain, options.max_exposure_gain);
    image.convertTo(compensated, CV_8U, *gain);
    return compensated;
  }

  // psi_0 and Z_0 of Eq. 14, 17 for segment s (see SensorTarget).
  bool TargetsEndKeyframe(int s) const {
    switch (options.sensor_target) {
      case SensorTarget::kEndKeyframe: return true;
      case SensorTarget::kSegmentMean: return false;
      case SensorTarget::kTurnAware: return TaughtTurnRate(s) > options.turn_target_rate_dps;
    }
    return false;
  }
  double TargetHeading(int s) const {
    return TargetsEndKeyframe(s) ? route.heading_deg[s + 1]
                                 : CircularMeanDegrees(route.heading_deg[s], route.heading_deg[s + 1]);
  }
  double TargetAltitude(int s) const {
    return TargetsEndKeyframe(s) ? route.altitude_m[s + 1] : 0.5 * (route.altitude_m[s] + route.altitude_m[s + 1]);
  }

  // Degrees per second the route turned through segment s while taught; 0
  // where its timing is unknown (a route taught from stills).
  double TaughtTurnRate(int s) const {
    if (route.timestamp.size() != route.heading_deg.size()) return 0;
    const double dt = route.timestamp[s + 1] - route.timestamp[s];
    if (!(dt > 0) || !std::isfinite(dt)) return 0;
    return std::abs(AngleDifferenceDegrees(route.heading_deg[s + 1], route.heading_deg[s])) / dt;
  }

  // 1 where the route runs straight or its timing is unknown (a route
  // taught from stills without timestamps); see full_turn_rate_dps.
  double TaughtTurnSpeedFactor(int s) const {
    if (options.full_turn_rate_dps <= 0) return 1;
    return std::clamp(1 - TaughtTurnRate(s) / options.full_turn_rate_dps, options.min_turn_speed_factor, 1.0);
  }
};

RepeatEngine::RepeatEngine() : impl_(std::make_unique<Impl>()) {}
RepeatEngine::~RepeatEngine() = default;
RepeatEngine::RepeatEngine(RepeatEngine&&) noexcept = default;
RepeatEngine& RepeatEngine::operator=(RepeatEngine&&) noexcept = default;
const LoadedRoute& RepeatEngine::route() const { return impl_->route; }
int RepeatEngine::segment_count() const { return impl_->segments(); }
RepeatState RepeatEngine::state() const { return impl_->state; }
int RepeatEngine::segment() const { return impl_->segment; }
void RepeatEngine::Relocalize() { impl_->state = RepeatState::kRelocalizing; }

Status RepeatEngine::Load(LoadedRoute route, const RepeatOptions& options) {
  Status status = options.Check();
  if (!status.ok()) return status;
  if (route.keyframes.segment_count() < 1) {
    return Status::FailedPrecondition("repeat: the route has " + std::to_string(route.keyframes.size()) +
                                      " keyframe(s); it needs at least 2");
  }
  if (route.heading_deg.size() != static_cast<std::size_t>(route.keyframes.size()) ||
      route.altitude_m.size() != route.heading_deg.size()) {
    return Status::InvalidArgument("repeat: the route's telemetry does not match its keyframes");
  }
  impl_ = std::make_unique<Impl>();
  impl_->route = std::move(route);
  impl_->options = options;
  int thumbnails = 0;
  for (double m : impl_->route.mean_intensity) {
    impl_->route_mean_intensity += m;
    thumbnails += m > 0 ? 1 : 0;
  }
  impl_->route_mean_intensity = thumbnails > 0 ? impl_->route_mean_intensity / thumbnails : 0;
  status = impl_->index.Build(impl_->route.keyframes, options.index);
  if (!status.ok()) return status.WithContext("repeat");
  impl_->localizer = std::make_unique<SegmentLocalizer>(&impl_->route.keyframes, options.localizer);
  impl_->localizer->SetIndex(&impl_->index);
  impl_->controller = FunnelLaneController(options.control);
  // The route says how its features were made; repeat makes them the same way.
  impl_->extractor = FeatureExtractor(impl_->route.info.extractor);
  impl_->loaded = true;
  return Status::Ok();
}

Status RepeatEngine::Start(std::optional<int> start_segment) {
  Impl& impl = *impl_;
  if (!impl.loaded) return Status::FailedPrecondition("repeat: Load() a route first");
  impl.lost_frames = impl.reached_frames = impl.backtrack_votes = 0;
  if (start_segment) {
    if (*start_segment < 0 || *start_segment >= impl.segments()) {
      return Status::InvalidArgument("repeat: start segment " + std::to_string(*start_segment) +
                                     " is not on the route (0-" + std::to_string(impl.segments() - 1) + ")");
    }
    impl.segment = *start_segment;
    impl.state = RepeatState::kTracking;
  } else {
    impl.segment = -1;
    impl.state = RepeatState::kRelocalizing;
  }
  impl.sequential = SequentialLocalizer(impl.options.sequential_options);
  Status status = start_segment ? impl.sequential.ResetAt(impl.segments(), *start_segment)
                                : impl.sequential.Reset(impl.segments());
  if (!status.ok()) return status;
  impl.started = true;
  return Status::Ok();
}

RepeatStep RepeatEngine::Step(const cv::Mat& image, const Telemetry& telemetry) {
  const auto start = Clock::now();
  Impl& impl = *impl_;
  RepeatStep step;
  step.state = impl.state;
  step.segment = impl.segment;
  auto hold = [&](Status status) {
    step.status = std::move(status);
    step.desired_heading_deg = std::isfinite(telemetry.heading_deg) ? telemetry.heading_deg : 0;
    step.desired_height_m = std::isfinite(telemetry.altitude_m) ? telemetry.altitude_m : 0;
    step.forward_speed_mps = 0;
    step.total_milliseconds = Ms(start);
    return step;
  };
  if (!impl.started) return hold(Status::FailedPrecondition("repeat: Start() was not called"));
  if (impl.state == RepeatState::kFinished) {
    step.desired_heading_deg = impl.route.heading_deg.back();
    step.desired_height_m = impl.route.altitude_m.back();
    step.total_milliseconds = Ms(start);
    return step;  // stays put at the end of the route
  }
  if (!std::isfinite(telemetry.heading_deg) || !std::isfinite(telemetry.altitude_m)) {
    return hold(Status::InvalidArgument(
        "repeat: heading or altitude telemetry is not a finite number; holding position"));
  }
  Status status = CheckImage8U(image, 1, 1, "repeat frame");
  if (!status.ok()) return hold(status);
  if (image.cols != impl.route.info.image_width || image.rows != impl.route.info.image_height) {
    return hold(Status::InvalidArgument(
        "repeat: frame is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
        " but the route was taught at " + std::to_string(impl.route.info.image_width) + "x" +
        std::to_string(impl.route.info.image_height) + "; scale frames to the taught size"));
  }
  const cv::Mat& frame = impl.CompensateExposure(image, &step.exposure_gain);
  const ExtractionStats extraction = impl.extractor.Extract(frame, &impl.features);
  if (!extraction.status.ok()) return hold(extraction.status);
  step.extract_milliseconds = extraction.total_milliseconds;

  const auto localize_start = Clock::now();
  const bool global = impl.state == RepeatState::kRelocalizing || impl.segment < 0;
  LocalizationResult result =
      global ? impl.localizer->LocalizeGlobal(impl.features)
             : impl.localizer->LocalizeWindow(impl.features, impl.segment, impl.options.window_radius);
  if (!result.status.ok()) return hold(result.status);
  step.relocalized = global;
  int chosen = result.best_segment;
  if (impl.options.sequential) {
    const SequentialUpdate update = impl.sequential.Update(result.candidates, result.scores);
    if (!update.status.ok()) return hold(update.status);
    // The belief may prefer a segment the window did not put first.
    if (result.best_segment >= 0) chosen = update.best_segment;
  }
  // Never move backwards past the window while tracking: the belief is
  // only trusted inside what was scored.
  if (!global && chosen >= 0 &&
      std::find(result.candidates.begin(), result.candidates.end(), chosen) == result.candidates.end()) {
    chosen = result.best_segment;
  }
  if (!global && chosen >= 0 && chosen < impl.segment) {
    if (++impl.backtrack_votes < impl.options.backtrack_frames) chosen = impl.segment;
  } else {
    impl.backtrack_votes = 0;
  }
  if (chosen >= 0 && chosen != result.best_segment) {
    const std::vector<int> one = {chosen};
    LocalizationResult single = impl.localizer->Localize(impl.features, one);
    if (single.status.ok()) {
      result.end_matches = std::move(single.end_matches);
      result.evidence.assign(single.evidence.begin(), single.evidence.end());
    }
  }
  step.localize_milliseconds = Ms(localize_start);
  step.candidates = result.candidates;
  step.scores = result.scores;
  step.entropy = result.entropy;

  const int matches = static_cast<int>(result.end_matches.size());
  for (const SegmentEvidence& e : result.evidence) {
    if (e.segment == chosen) {
      step.start_matches = e.start_sized.candidates > 0 ? e.start_sized : e.start_plain;
      step.end_matches = e.end_sized.candidates > 0 ? e.end_sized : e.end_plain;
    }
  }
  if (chosen < 0 || matches < impl.options.min_matches) {
    // Lost: fly the taught heading and height of the last known segment
    // (Eq. 14, 17 with only the sensor terms) until features reappear.
    ++impl.lost_frames;
    const int s = impl.segment >= 0 ? impl.segment : 0;
    step.state = impl.lost_frames >= impl.options.relocalize_after_lost_frames || impl.segment < 0
                     ? RepeatState::kRelocalizing
                     : RepeatState::kLost;
    impl.state = step.state;
    step.segment = impl.segment;
    step.control = impl.controller.Compute(impl.features, impl.route.keyframes.features(s + 1), {},
                                           telemetry.heading_deg, telemetry.altitude_m, impl.TargetHeading(s),
                                           impl.TargetAltitude(s));
    step.desired_heading_deg = step.control.desired_heading_deg;
    step.desired_height_m = step.control.desired_height_m;
    step.forward_speed_mps = impl.options.min_speed_mps;
    step.total_milliseconds = Ms(start);
    return step;
  }
  impl.lost_frames = 0;
  impl.segment = chosen;
  impl.state = RepeatState::kTracking;

  // Within the route the localizer moves the vehicle from segment to
  // segment (Algorithm 3, line 11); the end of the last one is detected by
  // the features themselves: the vehicle has reached the final keyframe
  // when its matched features have grown to the keyframe's size.
  const FeatureSet& end_keyframe = impl.route.keyframes.features(impl.segment + 1);
  step.size_ratio = MeanSizeRatio(impl.features, end_keyframe, result.end_matches);
  for (const FilteredMatch& m : result.end_matches) {
    const Keypoint& current = impl.features.keypoints[static_cast<std::size_t>(m.current)];
    const Keypoint& reference = end_keyframe.keypoints[static_cast<std::size_t>(m.reference)];
    step.matched_points.emplace_back(current.x, current.y);
    step.keyframe_points.emplace_back(reference.x, reference.y);
  }
  const bool last_segment = impl.segment + 1 >= impl.segments();
  const bool reached = step.size_ratio >= impl.options.reach_size_ratio &&
                       static_cast<int>(result.end_matches.size()) >= impl.options.reach_min_matches;
  impl.reached_frames = reached ? impl.reached_frames + 1 : 0;
  if (impl.reached_frames >= impl.options.reach_frames) {
    impl.reached_frames = 0;
    if (last_segment) {
      impl.state = RepeatState::kFinished;
    } else if (impl.options.advance_on_reach) {
      // Past the end keyframe though the views do not say so yet (a turn
      // taught on the spot: the next keyframes look elsewhere): move on.
      ++impl.segment;
      impl.sequential.ResetAt(impl.segments(), impl.segment);
      impl.backtrack_votes = 0;
    }
  }
  step.state = impl.state;
  step.segment = impl.segment;

  const int s = chosen;
  step.control = impl.controller.Compute(
      impl.features, impl.route.keyframes.features(s + 1), result.end_matches, telemetry.heading_deg,
      telemetry.altitude_m, impl.TargetHeading(s), impl.TargetAltitude(s));
  if (!step.control.status.ok()) return hold(step.control.status);
  step.desired_heading_deg = step.control.desired_heading_deg;
  step.desired_height_m = step.control.desired_height_m;
  if (impl.state == RepeatState::kFinished) {
    step.forward_speed_mps = 0;
  } else {
    const double confidence = std::clamp(
        static_cast<double>(matches - impl.options.min_matches) /
            std::max(1, impl.options.confident_matches - impl.options.min_matches),
        0.0, 1.0);
    step.forward_speed_mps = impl.options.min_speed_mps +
                             confidence * (impl.options.cruise_speed_mps - impl.options.min_speed_mps);
    // Slow down while turning towards the desired heading, down to a stop
    // beyond 30 degrees, as the pilot did: flying on while rotating carries
    // the vehicle wide of a turn that was taught on the spot.
    const double turn = std::abs(AngleDifferenceDegrees(step.desired_heading_deg, telemetry.heading_deg));
    step.forward_speed_mps *= std::cos(std::min(turn * impl.options.turn_slowdown, 90.0) * M_PI / 180);
    step.forward_speed_mps *= impl.TaughtTurnSpeedFactor(s);
  }
  step.total_milliseconds = Ms(start);
  return step;
}

}  // namespace retrace
