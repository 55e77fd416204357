#include "retrace/repeat/repeat_engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <string_view>
#include <system_error>

#include "retrace/core/angles.h"
#include "retrace/core/image.h"

namespace retrace {
namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point since) { return std::chrono::duration<double, std::milli>(Clock::now() - since).count(); }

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

const char* HeadingSourceName(HeadingSource source) {
  switch (source) {
    case HeadingSource::kFunnelLane: return "funnel-lane";
    case HeadingSource::kSensors: return "sensors";
    case HeadingSource::kImageCue: return "image-cue";
  }
  return "unknown";
}

const char* SteeringMatchesName(SteeringMatches choice) {
  switch (choice) {
    case SteeringMatches::kSizeRelation: return "size-relation";
    case SteeringMatches::kAnySize: return "any-size";
    case SteeringMatches::kSizeRelationElseAnySize: return "size-relation-else-any-size";
  }
  return "unknown";
}

Status RepeatOptions::Check() const {
  for (const Status& status :
       {tracking.Check(), index.Check(), control.Check(), targets.Check(), speed.Check(), reach.Check(), climbs.Check(),
        exposure.Check(), heading.Check(), lateral.Check(), sensor_bias.Check()}) {
    if (!status.ok()) return status.WithContext("repeat");
  }
  if (min_matches < 4) return Status::InvalidArgument("repeat: min_matches must be >= 4");
  if (speed.confident_matches < min_matches) {
    return Status::InvalidArgument("repeat: speed.confident_matches must be >= min_matches");
  }
  if (relocalize_after_lost_frames < 1) {
    return Status::InvalidArgument("repeat: relocalize_after_lost_frames must be >= 1");
  }
  if (place_known_start_matches < 0) {
    return Status::InvalidArgument("repeat: place_known_start_matches must be >= 0 (0 = off)");
  }
  if (std::string_view(SteeringMatchesName(steering)) == "unknown") {
    return Status::InvalidArgument("repeat: steering is not a known choice of matches");
  }
  return loose_steering.Check();
}

Status LooseSteeringOptions::Check() const {
  if (below_matches < 0) return Status::InvalidArgument("repeat: loose_steering.below_matches must be >= 0");
  if (!(distance_factor > 0) || !std::isfinite(distance_factor)) {
    return Status::InvalidArgument("repeat: loose_steering.distance_factor must be a positive number");
  }
  return Status::Ok();
}

struct RepeatEngine::Impl {
  LoadedRoute route;
  RepeatOptions options;
  KeyframeIndex index;
  std::unique_ptr<SegmentTracker> tracker;
  FunnelLaneController controller;
  RepeatFramePreparer preparer;  // for Step(image)
  RepeatFrame prepared;          // its buffers, kept from frame to frame
  SpeedPolicy speed;
  ReachDetector reach;
  ClimbOnTheSpot climbs;
  RouteOdometer odometer;           // for the final keyframe (ReachOptions::final_after_flown)
  bool ground_speed_known = false;  // this step's telemetry had a ground speed
  // Started at a given segment: its start keyframe is a place fix for the
  // odometer, once. A global localization fixes nothing (it may be
  // wrong by segments, and a fix behind the vehicle would hold the end
  // back); the next turn or climb on the spot does.
  bool fix_where_started = false;
  SensorBiasEstimator sensor_bias;
  HeadingGuide guide;
  bool loaded = false;
  bool started = false;
  RepeatState state = RepeatState::kRelocalizing;
  int segment = -1;
  int lost_frames = 0;
  // The last frame prepared while tracking or lost was equalized: the
  // light (dusk, haze) starves features, and frames stay equalized while
  // relocalizing (ExposureReference::starved_light).
  bool light_starved = false;
  std::vector<double> segment_seconds;           // taught, per segment (TaughtSegmentSeconds)
  std::vector<FilteredMatch> any_size_matches;   // this frame's, when the steering asked for them
  std::vector<FilteredMatch> loose_matches;      // this frame's, when the tight ones were few
  std::vector<FilteredMatch> before_homography;  // this frame's, for LateralCue::kEpipole
  // Per segment taught turning on the spot: the first segment of its run
  // of such segments (the turn), else -1; and the taught seconds from
  // that first segment's start to this segment's end.
  std::vector<int> turn_start;
  std::vector<double> turn_taught_seconds;
  // The turn the vehicle is in (its first segment, -1: none) and the
  // teach-clock seconds it has spent tracking in it (SpeedPolicy::
  // TurnBudget), and this step's share. Counted per turn, not per
  // segment: a tracker that flickers between two of a turn's segments
  // must not start the budget again at every flicker.
  int turn = -1;
  double seconds_in_turn = 0;
  double step_taught_seconds = 0;
  // The segment last entered and how far the vehicle has flown in it
  // since, in the teacher's seconds (ReachOptions::approach_overdue_after);
  // and the forward speed commanded by the last step, which the vehicle
  // flew until this frame.
  int approach = -1;
  double approach_flown_seconds = 0;
  double last_forward_speed_mps = 0;
  // The climb on the spot being hovered (its segment, -1: none) and the
  // teach-clock seconds spent hovering it (ClimbOnTheSpot::HoldOver).
  int hover = -1;
  double seconds_hovering = 0;
  double last_frame_stamp_s = std::numeric_limits<double>::quiet_NaN();  // NaN: no frame tracked since Start
  bool cue_read_last_step = false;
  // The route's means (each over the keyframes where it is known): the
  // reference while no segment is tracked.
  ExposureReference route_exposure;

  int segments() const { return route.keyframes.segment_count(); }
  // turn_start and turn_taught_seconds, from the taught turn rates.
  void FindTurns() {
    turn_start.assign(segment_seconds.size(), -1);
    turn_taught_seconds.assign(segment_seconds.size(), 0);
    for (std::size_t s = 0; s < segment_seconds.size(); ++s) {
      if (!speed.TurnsInPlace(TaughtTurnRate(route.meta, static_cast<int>(s)))) continue;
      const bool continues = s > 0 && turn_start[s - 1] >= 0;
      turn_start[s] = continues ? turn_start[s - 1] : static_cast<int>(s);
      turn_taught_seconds[s] = (continues ? turn_taught_seconds[s - 1] : 0) + segment_seconds[s];
    }
  }
  // Tracking in `chosen`: the time spent in the turn it is part of.
  void CountTurnTime(int chosen) {
    const int chosen_turn = turn_start[static_cast<std::size_t>(chosen)];
    seconds_in_turn =
        chosen_turn >= 0 && chosen_turn == turn ? seconds_in_turn + std::max(0.0, step_taught_seconds) : 0;
    turn = chosen_turn;
  }
  // An overdue turn taught on the spot ends on the heading (SpeedPolicy::
  // TurnDone); never the route's end, which is for the features to say.
  bool OverdueTurnDone(int chosen, double taught_turn_rate, const Telemetry& telemetry) const {
    if (chosen + 1 >= segments()) return false;
    const double end_heading_deg =
        sensor_bias.Correct({route.meta[static_cast<std::size_t>(chosen + 1)].heading_deg, 0}).heading_deg;
    return speed.TurnDone(taught_turn_rate, seconds_in_turn, turn_taught_seconds[static_cast<std::size_t>(chosen)],
                          AngleDifferenceDegrees(end_heading_deg, telemetry.heading_deg));
  }
  // Tracking in `chosen`: the distance flown in it since it was entered,
  // at the speed the last step commanded. Moved on into the turn after
  // it, the count is kept: a tracker that steps back into the approach
  // (its view still matches best) does not start it again.
  void CountApproach(int chosen) {
    if (approach >= 0 && chosen == approach + 1 && BeforeTurn(approach)) return;
    approach_flown_seconds = chosen == approach ? approach_flown_seconds + FlownThisStep() : 0;
    approach = chosen;
  }
  // How far the vehicle flew since the last frame at `speed_mps`, in the
  // teacher's seconds: the teach clock's time at that speed against the
  // cruise speed (which flies the teach pace).
  double FlownAt(double speed_mps) const {
    const double cruise = speed.options().cruise_speed_mps;
    return cruise > 0 ? std::max(0.0, step_taught_seconds) * speed_mps / cruise : 0;
  }
  // ... at the speed the last step commanded.
  double FlownThisStep() const { return FlownAt(last_forward_speed_mps); }
  // The odometer runs on the vehicle's own ground speed only; a frame
  // without one loses the count until the next place fix.
  void DeadReckon(const Telemetry& telemetry) {
    ground_speed_known = IsPlausibleGroundSpeed(telemetry.forward_speed_mps);
    if (ground_speed_known) {
      odometer.Fly(FlownAt(telemetry.forward_speed_mps));
    } else {
      odometer.Reset();
    }
  }
  // Tracking in `chosen`: a turn or climb taught on the spot (`still`)
  // fixes the vehicle's place at its end keyframe, and so does the
  // segment a run was started at (RouteOdometer).
  void FixPlace(int chosen, bool still) {
    if (!ground_speed_known) return;
    if (turn_start[static_cast<std::size_t>(chosen)] >= 0 || still) {
      odometer.FixAt(chosen + 1);
    } else if (fix_where_started) {
      odometer.FixAt(chosen);
    }
    fix_where_started = false;
  }
  // Whether segment s was taught turning on the spot, as the targets count it.
  bool TaughtTurning(int s) const { return TaughtTurningOnTheSpot(route.meta, s, options.targets); }
  // Whether segment s was taught climbing or descending on the spot
  // (SpeedPolicy::ClimbsInPlace).
  bool TaughtClimbing(int s) const { return speed.ClimbsInPlace(TaughtClimbRate(route.meta, s)); }
  // Whether the route turns on the spot after the chosen segment's end
  // keyframe (never the final one).
  bool BeforeTurn(int chosen) const { return chosen + 1 < segments() && TaughtTurning(chosen + 1); }
  // Whether the segment was taught flying forward: neither turning (there
  // the heading is the progress: SpeedPolicy::TurnDone) nor climbing on
  // the spot, where the views' expansion says nothing of progress.
  bool TaughtForward(int chosen) const { return !TaughtTurning(chosen) && !TaughtClimbing(chosen); }
  // Tracking in `chosen`: whether a climb on the spot is being hovered,
  // and for how long. Once begun it is hovered until its end keyframe is
  // reached, even where the tracker steps back into the segment before:
  // the vehicle hovers at that segment's end keyframe, whose view then
  // matches best, and flying that segment again would carry it forward
  // past the climb, a few tenths of a metre at each step back
  // (docs/simulator.md).
  void CountHover(int chosen, bool still) {
    const double dt = std::max(0.0, step_taught_seconds);
    if (hover >= 0 && chosen == hover - 1) {
      seconds_hovering += dt;
      // Held too long: the vehicle was not at the climb after all.
      if (climbs.HoldOver(seconds_hovering, segment_seconds[static_cast<std::size_t>(hover)])) hover = -1;
    } else if (still) {
      seconds_hovering = chosen == hover ? seconds_hovering + dt : 0;
      hover = chosen;
    } else {
      hover = -1;
    }
  }
  // Whether segment s was taught climbing or descending on the spot by
  // its rate and its keyframes' views (ClimbOnTheSpot), never the last
  // segment, whose end the views judge.
  bool StillClimb(int s) { return s + 1 < segments() && TaughtClimbing(s) && climbs.TaughtStill(route.keyframes, s); }
  // The approach to a turn, from a segment flown along, overdue.
  bool ApproachOverdue(int chosen) const {
    return chosen == approach && !TaughtTurning(chosen) && BeforeTurn(chosen) &&
           reach.ApproachOverdue(approach_flown_seconds, segment_seconds[static_cast<std::size_t>(chosen)]);
  }
  // psi_0 and Z_0 of segment s (SensorTargetOptions). A climb on the spot
  // aims at its end keyframe's height: the segment's mean would hold the
  // vehicle half-way up.
  SensorTargets TaughtTargets(int s) {
    SensorTargets taught = SegmentSensorTargets(route.meta, s, options.targets);
    if (StillClimb(s)) {
      taught.altitude_m = route.meta[static_cast<std::size_t>(s + 1)].altitude_m;
    }
    return taught;
  }
  // A climb or descent on the spot that the altimeter says is done, or
  // that has been hovered for too long (ClimbOnTheSpot).
  bool ClimbDone(int chosen, const Telemetry& telemetry) {
    if (!StillClimb(chosen)) return false;
    return climbs.HoldOver(seconds_hovering, segment_seconds[static_cast<std::size_t>(chosen)]) ||
           climbs.HeightReached(telemetry.altitude_m - sensor_bias.height_offset_m(),
                                route.meta[static_cast<std::size_t>(chosen)].altitude_m,
                                route.meta[static_cast<std::size_t>(chosen + 1)].altitude_m);
  }
  // The teach clock's time covered since the last tracked frame (-1: none
  // yet). A clock that steps back counts as no time.
  double TaughtSecondsSince(double stamp_s) {
    const double elapsed = std::isfinite(last_frame_stamp_s) ? std::max(0.0, stamp_s - last_frame_stamp_s) : -1;
    last_frame_stamp_s = stamp_s;
    return elapsed >= 0 ? elapsed * speed.Pace() : -1;
  }
  ExposureReference Exposure() const {
    if (segment < 0 || state == RepeatState::kRelocalizing) {
      ExposureReference reference = route_exposure;
      reference.starved_light = light_starved;
      return reference;
    }
    const int end = segment + 1;
    const KeyframeMeta& meta = route.meta[static_cast<std::size_t>(end)];
    return {meta.mean_intensity, meta.ground_intensity,
            static_cast<int>(route.keyframes.features(end).keypoints.size())};
  }
  // The route says how its features were made; repeat makes them the same way.
  RepeatFramePreparer MakeFramePreparer() const {
    return RepeatFramePreparer(route.info.extractor, options.exposure, options.heading);
  }
  void Lost(int candidate, const FeatureSet& features, const Telemetry& telemetry, RepeatStep* step);
  // The whole-image cue as the heading's visual term while lost: against
  // segment `s`'s end keyframe, or while relocalizing the candidate's.
  void SteerByCueWhileLost(int s, int candidate, const Telemetry& telemetry, RepeatStep* step);
  // Where the vehicle is beside the chosen segment (RepeatOptions::lateral).
  LateralOffsetEstimate EstimateLateral(int chosen, const FeatureSet& features, const FeatureSet& end_keyframe,
                                        const std::vector<FilteredMatch>& end_matches);
  void CheckHeading(int chosen, double psi0_deg, const Telemetry& telemetry, RepeatStep* step);
  // The matches the vehicle steers by, and the size relation they were
  // filtered under (kEnd, or kAny when every size's were asked for).
  struct SteeringChoice {
    const std::vector<FilteredMatch>& matches;
    SegmentEnd relation;
  };
  // RepeatOptions::steering's choice among the chosen segment's end
  // keyframe matches; every size's are matched only when needed.
  SteeringChoice SteeringMatchesOf(const FeatureSet& features, const TrackedSegment& tracked) {
    const std::vector<FilteredMatch>& sized = tracked.localization.end_matches;
    const bool any_size = options.steering == SteeringMatches::kAnySize ||
                          (options.steering == SteeringMatches::kSizeRelationElseAnySize &&
                           static_cast<int>(sized.size()) < options.min_matches);
    if (!any_size || tracked.segment < 0 || !tracker->EndMatchesAnySize(features, &any_size_matches).ok()) {
      return {sized, SegmentEnd::kEnd};
    }
    return {any_size_matches, SegmentEnd::kAny};
  }
  // RepeatOptions::loose_steering: the choice's matches, or the looser
  // chain's under the same size relation when the tight ones are few and
  // the loose ones more.
  const std::vector<FilteredMatch>& LooserWhereFew(const FeatureSet& features, const SteeringChoice& tight) {
    const LooseSteeringOptions& loose = options.loose_steering;
    if (!loose.enabled || static_cast<int>(tight.matches.size()) >= loose.below_matches) return tight.matches;
    if (!tracker->EndMatchesWithin(features, tight.relation, loose.distance_factor, &loose_matches).ok()) {
      return tight.matches;
    }
    return loose_matches.size() > tight.matches.size() ? loose_matches : tight.matches;
  }
  // Whether the chosen segment's end keyframe is reached this frame
  // (ReachOptions), judged on the size relation's matches.
  bool Reached(int chosen, int sized_matches, double size_ratio, double expansion);
  // `sized`: the end keyframe's matches under the size relation, which judge
  // whether it is reached; `end_matches`: those the vehicle steers by.
  void Tracking(int chosen, const FeatureSet& features, const std::vector<FilteredMatch>& sized,
                const std::vector<FilteredMatch>& end_matches, const Telemetry& telemetry, RepeatStep* step);
  // The cue's reading of keyframe k for this frame.
  HeadingCueReading ReadCue(int keyframe, RepeatStep* step) {
    HeadingCueReading reading =
        guide.Read(route.heading_cues, keyframe, controller.Gamma1(route.info.image_width, route.info.image_height));
    step->heading_milliseconds += reading.milliseconds;
    return reading;
  }
};

RepeatEngine::RepeatEngine() : impl_(std::make_unique<Impl>()) {}
RepeatEngine::~RepeatEngine() = default;
RepeatEngine::RepeatEngine(RepeatEngine&&) noexcept = default;
RepeatEngine& RepeatEngine::operator=(RepeatEngine&&) noexcept = default;
const LoadedRoute& RepeatEngine::route() const { return impl_->route; }
int RepeatEngine::segment_count() const { return impl_->segments(); }
RepeatState RepeatEngine::state() const { return impl_->state; }
ExposureReference RepeatEngine::exposure_reference() const { return impl_->Exposure(); }
bool RepeatEngine::expects_heading_cue() const {
  const Impl& impl = *impl_;
  return impl.options.heading.enabled && impl.route.heading_cues.available() &&
         (impl.state != RepeatState::kTracking || impl.cue_read_last_step);
}
bool RepeatEngine::wants_frames() const { return impl_->state != RepeatState::kFinished; }
RepeatFramePreparer RepeatEngine::MakeFramePreparer() const { return impl_->MakeFramePreparer(); }
int RepeatEngine::segment() const { return impl_->segment; }
void RepeatEngine::Relocalize() { impl_->state = RepeatState::kRelocalizing; }

namespace {

// Each of the route's brightness means over the keyframes where it is
// known; the feature count over the keyframes in memory (none for a route
// read on demand: reading every keyframe to count would undo the cache).
ExposureReference RouteExposure(const LoadedRoute& route) {
  double mean = 0, ground = 0;
  int means = 0, grounds = 0;
  for (const KeyframeMeta& m : route.meta) {
    mean += m.mean_intensity;
    means += m.mean_intensity > 0 ? 1 : 0;
    ground += m.ground_intensity;
    grounds += m.ground_intensity > 0 ? 1 : 0;
  }
  ExposureReference reference;
  reference.mean_intensity = means > 0 ? mean / means : 0;
  reference.ground_intensity = grounds > 0 ? ground / grounds : 0;
  if (!route.keyframes.on_demand() && !route.keyframes.empty()) {
    double features = 0;
    for (int k = 0; k < route.keyframes.size(); ++k)
      features += static_cast<double>(route.keyframes.features(k).size());
    reference.features = static_cast<int>(features / route.keyframes.size());
  }
  return reference;
}

}  // namespace

Status RepeatEngine::Load(LoadedRoute route, const RepeatOptions& options) {
  Status status = options.Check();
  if (!status.ok()) return status;
  if (route.keyframes.segment_count() < 1) {
    return Status::FailedPrecondition("repeat: the route has " + std::to_string(route.keyframes.size()) +
                                      " keyframe(s); it needs at least 2");
  }
  if (route.meta.size() != static_cast<std::size_t>(route.keyframes.size())) {
    return Status::InvalidArgument("repeat: the route's metadata does not match its keyframes");
  }
  impl_ = std::make_unique<Impl>();
  Impl& impl = *impl_;
  impl.route = std::move(route);
  impl.options = options;
  impl.route_exposure = RouteExposure(impl.route);
  // The route's own index when it was made with these options (LoadRoute
  // restores the stored one); else one is built here.
  if (impl.route.index.built() && impl.route.index.keyframes() == impl.route.size() &&
      impl.route.index.options() == options.index) {
    impl.index = std::move(impl.route.index);
  } else {
    status = impl.index.Build(impl.route.keyframes, options.index);
    if (!status.ok()) return status.WithContext("repeat");
  }
  impl.tracker = std::make_unique<SegmentTracker>(&impl.route.keyframes, &impl.index, options.tracking);
  impl.segment_seconds = TaughtSegmentSeconds(impl.route.meta);
  impl.speed = SpeedPolicy(options.speed);
  impl.FindTurns();
  status = impl.tracker->SetSegmentDurations(impl.segment_seconds);
  if (status.ok()) status = impl.tracker->SetKeyframeHeights(TaughtHeights(impl.route.meta));
  if (status.ok()) status = impl.tracker->SetKeyframeHeadings(TaughtHeadings(impl.route.meta));
  if (!status.ok()) return status.WithContext("repeat");
  impl.controller = FunnelLaneController(options.control);
  impl.preparer = impl.MakeFramePreparer();
  impl.reach = ReachDetector(options.reach);
  impl.climbs = ClimbOnTheSpot(options.climbs, options.tracking.localizer.filter, impl.segments());
  impl.odometer = RouteOdometer(impl.segment_seconds);
  impl.guide = HeadingGuide(options.heading);
  impl.sensor_bias = SensorBiasEstimator(options.sensor_bias);
  impl.loaded = true;
  return Status::Ok();
}

Status RepeatEngine::Start(std::optional<int> start_segment) {
  Impl& impl = *impl_;
  if (!impl.loaded) return Status::FailedPrecondition("repeat: Load() a route first");
  impl.lost_frames = 0;
  impl.light_starved = false;
  impl.turn = -1;
  impl.seconds_in_turn = 0;
  impl.approach = -1;
  impl.approach_flown_seconds = 0;
  impl.last_forward_speed_mps = 0;
  impl.hover = -1;
  impl.seconds_hovering = 0;
  impl.odometer.Reset();
  impl.fix_where_started = start_segment.has_value();
  impl.last_frame_stamp_s = std::numeric_limits<double>::quiet_NaN();
  impl.reach.Reset();
  impl.sensor_bias.Reset();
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
  Status status = impl.tracker->Start(start_segment);
  if (!status.ok()) return status;
  impl.started = true;
  return Status::Ok();
}

void RepeatFramePreparer::Prepare(const cv::Mat& image, const ExposureReference& reference, bool make_cue,
                                  RepeatFrame* frame) {
  frame->exposure_gain = 1;
  frame->equalized = false;
  frame->extract_milliseconds = 0;
  frame->cue_made = false;
  frame->status = CheckImage8U(image, 1, 1, "repeat frame");
  if (!frame->status.ok()) {
    frame->image = image;
    frame->features.clear();
    return;
  }
  frame->image = exposure_.Apply(image, reference, &frame->exposure_gain);
  // The cue needs only the image: made on a second core while the features
  // are extracted (a companion computer has several; the cue is 0.8 ms at
  // 640x480, a fifth of a step).
  std::future<Status> cue;
  if (make_cue) cue = MakeCueAside(frame);
  ExtractionStats extraction = extractor_.Extract(frame->image, &frame->features);
  frame->extract_milliseconds = extraction.total_milliseconds;
  if (extraction.status.ok() && exposure_.Starved(static_cast<int>(frame->features.size()), reference)) {
    extraction = extractor_.Extract(exposure_.Equalize(frame->image), &frame->features);
    frame->extract_milliseconds += extraction.total_milliseconds;
    frame->equalized = true;
  }
  frame->status = extraction.status;
  if (make_cue) {
    frame->cue_status = cue.get();
    frame->cue_made = true;
  }
}

std::future<Status> RepeatFramePreparer::MakeCueAside(RepeatFrame* frame) {
  auto make = [this, frame] {
    try {
      return MakeImageCue(frame->image, guide_.cue, &frame->cue, &cue_scratch_);
    } catch (const std::exception& e) {
      return Status::Internal(std::string("heading cue: ") + e.what());
    }
  };
  if (guide_.frame_cue_in_parallel) {
    try {
      return std::async(std::launch::async, make);
    } catch (const std::system_error&) {
      // No thread to be had: made when taken, after the extraction.
    }
  }
  return std::async(std::launch::deferred, make);
}

RepeatStep RepeatEngine::Step(const cv::Mat& image, const Telemetry& telemetry) {
  const auto start = Clock::now();
  Impl& impl = *impl_;
  if (wants_frames()) impl.preparer.Prepare(image, impl.Exposure(), expects_heading_cue(), &impl.prepared);
  RepeatStep step = Step(impl.prepared, telemetry);
  step.total_milliseconds = Ms(start);  // preparation included
  return step;
}

RepeatStep RepeatEngine::Step(const RepeatFrame& frame, const Telemetry& telemetry) {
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
    impl.last_forward_speed_mps = 0;
    step.total_milliseconds = Ms(start);
    return step;
  };
  if (!impl.started) return hold(Status::FailedPrecondition("repeat: Start() was not called"));
  if (impl.state == RepeatState::kFinished) {
    step.desired_heading_deg = impl.route.meta.back().heading_deg;
    step.desired_height_m = impl.route.meta.back().altitude_m;
    step.total_milliseconds = Ms(start);
    return step;  // stays put at the end of the route
  }
  if (!std::isfinite(telemetry.heading_deg) || !std::isfinite(telemetry.altitude_m)) {
    return hold(
        Status::InvalidArgument("repeat: heading or altitude telemetry is not a finite number; holding position"));
  }
  if (!frame.status.ok()) return hold(frame.status);
  const cv::Mat& image = frame.image;
  if (image.cols != impl.route.info.image_width || image.rows != impl.route.info.image_height) {
    return hold(
        Status::InvalidArgument("repeat: frame is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                " but the route was taught at " + std::to_string(impl.route.info.image_width) + "x" +
                                std::to_string(impl.route.info.image_height) + "; scale frames to the taught size"));
  }
  step.exposure_gain = frame.exposure_gain;
  step.equalized = frame.equalized;
  // Prepared while relocalizing, the frame was equalized because the light
  // was judged starved before: it says nothing new about the light.
  if (impl.state != RepeatState::kRelocalizing) impl.light_starved = frame.equalized;
  step.extract_milliseconds = frame.extract_milliseconds;
  if (frame.cue_made) {
    impl.guide.SetFrame(image, frame.cue, frame.cue_status);
  } else {
    impl.guide.SetFrame(image);
  }
  const FeatureSet& features = frame.features;

  const auto localize_start = Clock::now();
  // The altimeter in the teach's terms: less the offset learnt so far.
  const double taught_frame_height = telemetry.altitude_m - impl.sensor_bias.height_offset_m();
  impl.step_taught_seconds = impl.TaughtSecondsSince(telemetry.timestamp);
  impl.DeadReckon(telemetry);
  // ... and the compass likewise.
  const double taught_frame_heading = WrapDegrees360(telemetry.heading_deg - impl.sensor_bias.heading_offset_deg());
  TrackedSegment tracked = impl.tracker->Track(features, impl.segment, impl.state == RepeatState::kRelocalizing,
                                               impl.step_taught_seconds, taught_frame_height, taught_frame_heading);
  if (!tracked.status.ok()) return hold(tracked.status);
  if (tracked.global) {  // the place is the views' guess now
    impl.odometer.Reset();
    impl.fix_where_started = false;
  }
  step.localize_milliseconds = Ms(localize_start);
  step.relocalized = tracked.global;
  step.candidates = tracked.localization.candidates;
  step.scores = tracked.localization.scores;
  step.entropy = tracked.localization.entropy;
  const int chosen = tracked.segment;
  const Impl::SteeringChoice steering = impl.SteeringMatchesOf(features, tracked);
  const int matches = static_cast<int>(steering.matches.size());
  if (chosen >= 0) {
    const SegmentEvidence& e = tracked.evidence;
    step.start_matches = e.start_sized.candidates > 0 ? e.start_sized : e.start_plain;
    step.end_matches = e.end_sized.candidates > 0 ? e.end_sized : e.end_plain;
  }
  if (chosen < 0 || matches < impl.options.min_matches) {
    impl.Lost(chosen, features, telemetry, &step);
  } else {
    const std::vector<FilteredMatch>& steer_by = impl.LooserWhereFew(features, steering);
    impl.Tracking(chosen, features, tracked.localization.end_matches, steer_by, telemetry, &step);
    if (!step.control.status.ok()) return hold(step.control.status);
  }
  impl.cue_read_last_step = step.heading_cue.keyframe >= 0;
  impl.last_forward_speed_mps = step.forward_speed_mps;
  step.odometer = impl.odometer.reading();
  step.total_milliseconds = Ms(start);
  return step;
}

// Too few matches: fly the taught heading and height of the last known
// segment (Eq. 14, 17 with only the sensor terms) until features reappear,
// and after a while localize over the whole route again, unless the
// segment's start keyframe still knows the place (place_known_start_matches:
// then on, faster, without counting towards the search). The heading's
// visual term comes from the whole-image cue when it is confident: against
// the segment's end keyframe, or while relocalizing the end keyframe of
// the segment the global search liked best (`candidate`, -1: none).
void RepeatEngine::Impl::Lost(int candidate, const FeatureSet& features, const Telemetry& telemetry, RepeatStep* step) {
  // The localizer may have moved on to the next segment, whose start
  // keyframe (the end one just flown to) is what it matched.
  const bool place_known = options.place_known_start_matches > 0 && segment >= 0 &&
                           (candidate == segment || candidate == segment + 1) && state != RepeatState::kRelocalizing &&
                           step->start_matches.after_ransac >= options.place_known_start_matches;
  if (place_known) {
    segment = candidate;
  } else {
    ++lost_frames;
  }
  const int s = segment >= 0 ? segment : 0;
  state = lost_frames >= options.relocalize_after_lost_frames || segment < 0 ? RepeatState::kRelocalizing
                                                                             : RepeatState::kLost;
  step->state = state;
  step->segment = segment;
  const SensorTargets targets = sensor_bias.Correct(TaughtTargets(s));
  step->control = controller.Compute(features, route.keyframes.features(s + 1), {}, telemetry.heading_deg,
                                     telemetry.altitude_m, targets.heading_deg, targets.altitude_m);
  step->heading_source = HeadingSource::kSensors;
  step->desired_heading_deg = step->control.desired_heading_deg;
  step->desired_height_m = step->control.desired_height_m;
  SteerByCueWhileLost(s, candidate, telemetry, step);
  step->forward_speed_mps =
      place_known ? speed.PlaceKnownSpeed(step->start_matches.after_ransac, options.min_matches,
                                          AngleDifferenceDegrees(step->desired_heading_deg, telemetry.heading_deg),
                                          TaughtTurnRate(route.meta, s), TaughtClimbRate(route.meta, s))
                  : speed.lost_speed();
}

void RepeatEngine::Impl::SteerByCueWhileLost(int s, int candidate, const Telemetry& telemetry, RepeatStep* step) {
  if (!options.heading.enabled || !route.heading_cues.available()) return;
  int aim = s;
  step->heading_cue = ReadCue(s + 1, step);
  if (!step->heading_cue.confident && state == RepeatState::kRelocalizing && candidate >= 0 && candidate != s) {
    aim = candidate;
    step->heading_cue = ReadCue(candidate + 1, step);
  }
  if (!step->heading_cue.confident) return;
  // Eq. 14 with the cue as the visual term and the psi_0 of the segment
  // whose keyframe it matched.
  step->heading_source = HeadingSource::kImageCue;
  step->desired_heading_deg =
      BlendHeadingDegrees(telemetry.heading_deg, step->heading_cue.correction_deg,
                          sensor_bias.Correct(SegmentSensorTargets(route.meta, aim, options.targets)).heading_deg,
                          controller.options().eta1);
}

// The final keyframe is judged on where its near features sit, and so is
// a keyframe before a turn taught on the spot when asked (ReachOptions);
// any other on the size ratio.
bool RepeatEngine::Impl::Reached(int chosen, int sized_matches, double size_ratio, double expansion) {
  const bool final_keyframe = chosen + 1 >= segments();
  const bool before_turn = options.reach.expansion_before_turns && BeforeTurn(chosen);
  if (final_keyframe) return reach.UpdateFinal(size_ratio, sized_matches, expansion, odometer.reading());
  if (!before_turn) return reach.Update(size_ratio, sized_matches);
  return reach.UpdateBeforeTurn(size_ratio, sized_matches, expansion, TaughtForward(chosen));
}

// Localized in `chosen`: move there, check whether its end keyframe is
// reached, and steer by the funnel lane towards it (Algorithm 3, lines 9-13).
void RepeatEngine::Impl::Tracking(int chosen, const FeatureSet& features, const std::vector<FilteredMatch>& sized,
                                  const std::vector<FilteredMatch>& end_matches, const Telemetry& telemetry,
                                  RepeatStep* step) {
  lost_frames = 0;
  // Judged before any keyframe is held by reference: judging the first
  // time reads the segment's keyframes.
  const bool still = StillClimb(chosen);
  CountTurnTime(chosen);
  CountApproach(chosen);
  CountHover(chosen, still);
  FixPlace(chosen, still);
  segment = chosen;
  state = RepeatState::kTracking;
  // Within the route the localizer moves the vehicle from segment to
  // segment (Algorithm 3, line 11); the end of the last one is detected by
  // the features themselves.
  const FeatureSet& end_keyframe = route.keyframes.features(chosen + 1);
  // Reached is judged on the size relation's matches, whose ratio stays
  // below 1 until the keyframe (ReachOptions): with every size the ratio
  // passes 1 a segment early. The funnel lane, the lost test and the speed
  // take the steering matches.
  step->size_ratio = MeanSizeRatio(features, end_keyframe, sized);
  step->expansion = SignedExpansion(features, end_keyframe, sized);
  for (const FilteredMatch& m : end_matches) {
    const Keypoint& current = features.keypoints[static_cast<std::size_t>(m.current)];
    const Keypoint& reference = end_keyframe.keypoints[static_cast<std::size_t>(m.reference)];
    step->matched_points.emplace_back(current.x, current.y);
    step->keyframe_points.emplace_back(reference.x, reference.y);
  }
  const int matches = static_cast<int>(end_matches.size());
  const double taught_turn_rate = TaughtTurnRate(route.meta, chosen);
  const SensorTargets taught = TaughtTargets(chosen);
  const SensorTargets targets = sensor_bias.Correct(taught);
  // On the spot the views differ in height only: a reach they show is
  // noise, and the altimeter judges (ClimbDone).
  const bool reached = !still && Reached(chosen, static_cast<int>(sized.size()), step->size_ratio, step->expansion);
  const bool turned = OverdueTurnDone(chosen, taught_turn_rate, telemetry);
  const bool overdue = ApproachOverdue(chosen);
  // Past the end keyframe by the heading, the distance or the height,
  // whatever the views say.
  const bool past = turned || overdue || ClimbDone(chosen, telemetry);
  if (reached || past) {
    if (segment + 1 >= segments()) {
      state = RepeatState::kFinished;
    } else if (options.reach.advance_on_reach || past) {
      // Past the end keyframe though the views do not say so yet (a turn
      // taught on the spot: the next keyframes look elsewhere): move on.
      ++segment;
      tracker->MoveTo(segment);
    }
  }
  step->state = state;
  step->segment = segment;

  step->control = controller.Compute(features, end_keyframe, end_matches, telemetry.heading_deg, telemetry.altitude_m,
                                     targets.heading_deg, targets.altitude_m);
  if (!step->control.status.ok()) return;
  sensor_bias.Update(telemetry.heading_deg + step->control.visual_heading_correction_deg,
                     telemetry.altitude_m + step->control.visual_height_correction_m, taught, matches,
                     taught_turn_rate);
  step->heading_bias_deg = sensor_bias.heading_offset_deg();
  step->height_bias_m = sensor_bias.height_offset_m();
  step->heading_source = HeadingSource::kFunnelLane;
  step->desired_heading_deg = step->control.desired_heading_deg;
  step->desired_height_m = step->control.desired_height_m;
  CheckHeading(chosen, targets.heading_deg, telemetry, step);
  if (state == RepeatState::kFinished) {
    step->forward_speed_mps = 0;
    return;
  }
  if (hover >= 0) {  // the pilot climbed in place
    step->hovering_climb = true;
    step->forward_speed_mps = 0;
    return;
  }
  step->forward_speed_mps =
      speed.ForwardSpeed(static_cast<int>(end_matches.size()), options.min_matches,
                         AngleDifferenceDegrees(step->desired_heading_deg, telemetry.heading_deg), taught_turn_rate,
                         TaughtClimbRate(route.meta, chosen)) *
      speed.TurnBudget(taught_turn_rate, seconds_in_turn, turn_taught_seconds[static_cast<std::size_t>(chosen)]);
  step->lateral = EstimateLateral(chosen, features, end_keyframe, end_matches);
  step->lateral_speed_mps = LateralSpeed(step->lateral, options.lateral, step->forward_speed_mps);
}

LateralOffsetEstimate RepeatEngine::Impl::EstimateLateral(int chosen, const FeatureSet& features,
                                                          const FeatureSet& end_keyframe,
                                                          const std::vector<FilteredMatch>& end_matches) {
  if (!options.lateral.enabled) return {};
  const double focal_px = controller.FocalLengthPx(end_keyframe.image_width, end_keyframe.image_height);
  if (options.lateral.cue == LateralCue::kGroundPlane) {
    return EstimateLateralOffset(features, end_keyframe, end_matches,
                                 route.meta[static_cast<std::size_t>(chosen + 1)].altitude_m, focal_px,
                                 options.lateral);
  }
  if (!tracker->EndMatchesBeforeHomography(features, &before_homography).ok()) return {};
  return EstimateOffsetByEpipole(features, end_keyframe, before_homography, focal_px, options.lateral);
}

// On few matches a handful of wrong ones can swing the funnel lane's mean
// (Eq. 14); the whole view cannot be swung that way. When the cue is
// confident and disagrees by more than max_disagreement_deg, it replaces
// the funnel lane's visual term.
void RepeatEngine::Impl::CheckHeading(int chosen, double psi0_deg, const Telemetry& telemetry, RepeatStep* step) {
  if (!options.heading.enabled || step->control.features >= options.heading.check_below_matches ||
      !route.heading_cues.available()) {
    return;
  }
  step->heading_cue = ReadCue(chosen + 1, step);
  if (!step->heading_cue.confident ||
      std::abs(step->heading_cue.correction_deg - step->control.visual_heading_correction_deg) <=
          options.heading.max_disagreement_deg) {
    return;
  }
  step->heading_source = HeadingSource::kImageCue;
  step->desired_heading_deg =
      BlendHeadingDegrees(telemetry.heading_deg, step->heading_cue.correction_deg, psi0_deg, controller.options().eta1);
}

}  // namespace retrace
