#pragma once

#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "retrace/control/funnel_lane.h"
#include "retrace/control/lateral_offset.h"
#include "retrace/core/status.h"
#include "retrace/core/telemetry.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/segment_tracker.h"
#include "retrace/repeat/climb_on_the_spot.h"
#include "retrace/repeat/exposure_compensator.h"
#include "retrace/repeat/heading_guide.h"
#include "retrace/repeat/reach_detector.h"
#include "retrace/repeat/repeat_state.h"
#include "retrace/repeat/route_odometer.h"
#include "retrace/repeat/sensor_bias.h"
#include "retrace/repeat/sensor_targets.h"
#include "retrace/repeat/speed_policy.h"
#include "retrace/route/route_loader.h"

namespace retrace {

// Which of the end keyframe's matches steer the funnel lane, set the speed
// and count against min_matches. Algorithm 3, line 12 names them {F^M_s}
// without saying after which stage of the filter.
enum class SteeringMatches {
  // Algorithm 2's F^{M,4}, the matches that scored the segment: the end
  // keyframe keeps only features no larger now than when it was taught.
  kSizeRelation,
  // Algorithm 1's chain (distance and RANSAC): every feature of the end
  // keyframe seen again, whatever its size.
  kAnySize,
  // The size relation's matches, or every size when those are fewer than
  // min_matches. The size relation tells segments apart, which the funnel
  // lane does not need; near the end keyframe it drops the features just
  // grown past their taught size, and on a walk repeated from the other
  // side of the path that left too few (docs/teach_repeat.md). Where it
  // leaves enough it steers better: every size at once raised the demo
  // flight's cross-track maximum from 0.59 to 0.73 m.
  kSizeRelationElseAnySize,
};
const char* SteeringMatchesName(SteeringMatches choice);  // "size-relation", "any-size", "size-relation-else-any-size"

// While tracking on few steering matches, the funnel lane steers by the end
// keyframe's matches through a looser distance stage (the same size choice
// and homography) when those are more. Under a changed light the right
// matches' Hamming distances rise past the paper's limit (Algorithm 1 line
// 3: 0.5 x the mean); a looser limit keeps them. Localization and the lost
// test keep the paper's filter: its tightness is what tells neighbouring
// keyframes apart (docs/simulator.md, "What a changed light does to the
// matches").
struct LooseSteeringOptions {
  bool enabled = false;
  int below_matches = 20;        // the tight matches fewer than this
  double distance_factor = 1.0;  // x the mean nearest distance, as Algorithm 1's
  Status Check() const;
};

// Algorithm 3's parts, each with its own options: which segment the
// vehicle is in (SegmentTracker), where psi_0 and Z_0 come from, how fast
// to fly, when a keyframe is reached, and the exposure of the frames.
struct RepeatOptions {
  SegmentTrackerOptions tracking;
  SteeringMatches steering = SteeringMatches::kSizeRelationElseAnySize;
  LooseSteeringOptions loose_steering;
  // Keyframe index for global (re)localization; built when the route loads.
  KeyframeIndexOptions index;
  FunnelLaneOptions control;
  SensorTargetOptions targets;
  SpeedPolicyOptions speed;
  ReachOptions reach;
  // Climbs and descents taught on the spot: hovered, aimed at the end
  // keyframe's height and judged done by the altimeter.
  ClimbOnTheSpotOptions climbs;
  ExposureOptions exposure;
  // The whole-image heading cue while lost or relocalizing, and as a check
  // on a funnel lane with few matches (a route without cues flies without).
  HeadingGuideOptions heading;
  // While tracking, a sideways velocity that takes back an offset from the
  // taught path (issue 18), read from the end keyframe's ground matches.
  LateralOffsetOptions lateral;
  // psi_0 and Z_0 read on today's magnetometer and altimeter, whose offsets
  // from the teach's are learnt from the funnel lane while it is sure.
  SensorBiasOptions sensor_bias;
  // Lost handling: fewer surviving matches with the segment's end keyframe
  // than this makes the frame "lost" (6: on the gardens-point walk repeated
  // from the other side of the path, 12 left 40 % of frames lost while 5-6
  // tracked 99 % of them within one segment); after relocalize_after_lost_frames
  // lost frames in a row, localize over the whole route again. While lost,
  // the vehicle flies the taught heading and height of the last known
  // segment (Eq. 14, 17 with only the sensor terms; the heading cue, when
  // confident, as the visual term) at the speed policy's lowest speed.
  int min_matches = 6;
  int relocalize_after_lost_frames = 10;
  // A lost frame whose segment's start keyframe still has this many
  // matches is not counted towards relocalizing: the place is known, only
  // the end keyframe is blind (far, or washed out by haze: docs/simulator.md,
  // "A blind end keyframe"), and a search of the whole route would find
  // less than the segment already has. 0: every lost frame counts (the
  // paper's Algorithm 3). Such a frame flies at
  // SpeedPolicyOptions::place_known_speed_factor of what the start
  // keyframe's matches would give, not at the lowest speed.
  int place_known_start_matches = 20;
  Status Check() const;
};

// Where a step's visual heading term came from.
enum class HeadingSource {
  kFunnelLane,  // the matched features (Eq. 13)
  kSensors,     // none: psi_0 alone (lost, no confident cue)
  kImageCue,    // the whole-image cue (lost, or it overruled a funnel lane on few matches)
};
const char* HeadingSourceName(HeadingSource source);  // "funnel-lane", "sensors", "image-cue"

struct RepeatStep {
  Status status;  // not OK: this frame could not be used; the command is "hold"
  RepeatState state = RepeatState::kRelocalizing;
  int segment = -1;
  bool relocalized = false;  // this frame ran a global localization
  std::vector<int> candidates;
  std::vector<double> scores;
  double entropy = 0;
  // Algorithm 2 counts with the segment's two keyframes.
  MatchFilterStats start_matches;
  MatchFilterStats end_matches;
  double size_ratio = 0;  // mean current / end-keyframe feature size
  // SignedExpansion of the same matches: where the near features sit
  // against where the end keyframe saw them (< 0 before it, 0 at it).
  double expansion = 0;
  // The end keyframe's surviving matches, the features the funnel lane
  // steers by (the paper's Fig. 20): pixel positions in this frame and in
  // the keyframe, pairwise.
  std::vector<cv::Point2f> matched_points;
  std::vector<cv::Point2f> keyframe_points;
  FunnelLaneCommand control;
  HeadingSource heading_source = HeadingSource::kSensors;
  // The cue's reading when one was taken this frame (keyframe -1: none).
  HeadingCueReading heading_cue;
  double desired_heading_deg = 0;
  double desired_height_m = 0;
  double forward_speed_mps = 0;
  // Hovering for a climb or descent taught on the spot (ClimbOnTheSpot):
  // the forward speed is zero for that, not for a turn or a lost view.
  bool hovering_climb = false;
  // The dead reckoning since the last place fix, after this step
  // (ReachOptions::final_after_flown).
  RouteOdometerReading odometer;
  LateralOffsetEstimate lateral;  // tracking: where the vehicle is beside the taught path
  double lateral_speed_mps = 0;   // + = right
  // The sensors' offsets from the teach's as learnt so far (SensorBiasEstimator).
  double heading_bias_deg = 0, height_bias_m = 0;
  double exposure_gain = 1;  // applied to this frame before extraction
  bool equalized = false;    // its features were extracted again, locally equalized (ExposureOptions)
  double extract_milliseconds = 0;
  double localize_milliseconds = 0;
  double heading_milliseconds = 0;  // every heading cue reading of the step
  double total_milliseconds = 0;
};

// What a repeat step needs of a frame before the engine's state is
// consulted: the frame with its exposure brought towards the reference
// (RepeatEngine::exposure_reference()) and its features. Extraction is the
// costly part of a step (about 0.2 s at 4095x1024, against a few ms for
// the rest), so a caller that guards the engine with a lock (the
// Navigator) prepares frames outside it and hands them in with
// Step(RepeatFrame).
struct RepeatFrame {
  Status status;  // not OK: the frame cannot be used (Step() holds with this)
  cv::Mat image;  // exposure-compensated 8-bit grey (the preparer's or the caller's pixels)
  FeatureSet features;
  double exposure_gain = 1;
  bool equalized = false;  // starved, so its features are the equalized frame's (ExposureOptions)
  double extract_milliseconds = 0;
  // The frame's whole-image heading cue, when it was asked for: making it
  // costs as much as a tenth of extraction and grows with the frame.
  bool cue_made = false;
  ImageCue cue;
  Status cue_status;
};

// Makes RepeatFrames as the engine it came from (RepeatEngine::MakeFramePreparer)
// would. Not thread-safe: one per thread that prepares frames.
class RepeatFramePreparer {
 public:
  RepeatFramePreparer() = default;
  RepeatFramePreparer(const FeatureExtractorOptions& extractor, const ExposureOptions& exposure,
                      const HeadingGuideOptions& guide)
      : extractor_(extractor), exposure_(exposure), guide_(guide) {}
  // Reuses *frame's buffers; `reference` as ExposureCompensator::Apply.
  // `make_cue`: make the frame's heading cue too (RepeatEngine::expects_heading_cue()).
  void Prepare(const cv::Mat& image, const ExposureReference& reference, bool make_cue, RepeatFrame* frame);

 private:
  std::future<Status> MakeCueAside(RepeatFrame* frame);
  FeatureExtractor extractor_;
  ExposureCompensator exposure_;
  HeadingGuideOptions guide_;
  ImageCueScratch cue_scratch_;
};

// Algorithm 3 of the seed paper: localize, then steer by the funnel lane
// towards the end of the current segment, frame after frame. The same
// object serves every vehicle through the Navigator (navigator/), which
// turns its desired heading and height into velocity set-points. Not
// thread-safe.
class RepeatEngine {
 public:
  RepeatEngine();
  ~RepeatEngine();
  RepeatEngine(RepeatEngine&&) noexcept;
  RepeatEngine& operator=(RepeatEngine&&) noexcept;

  // Takes the route (moved in) and prepares the index.
  Status Load(LoadedRoute route, const RepeatOptions& options = {});
  // Starts a repeat run. Without a segment the first frame localizes over
  // the whole route (Algorithm 3, lines 4-6).
  Status Start(std::optional<int> start_segment = std::nullopt);
  // One frame: an 8-bit image of the taught resolution and its telemetry.
  RepeatStep Step(const cv::Mat& image, const Telemetry& telemetry);
  // The same for a frame prepared by MakeFramePreparer()'s preparer with
  // exposure_reference() and expects_heading_cue() as they were when
  // preparation began. Without a prepared cue, one is made here if needed.
  RepeatStep Step(const RepeatFrame& frame, const Telemetry& telemetry);
  // A preparer making frames as this route's features were made. Call
  // after Load().
  RepeatFramePreparer MakeFramePreparer() const;
  // The brightness a frame should be brought to and the features it should
  // have: the current segment's end keyframe's, or the route's means while
  // relocalizing.
  ExposureReference exposure_reference() const;
  // Whether the next step will likely read the frame's heading cue: while
  // lost or relocalizing, and after a step that read one (few matches).
  bool expects_heading_cue() const;
  // False once the route's end is reached: Step() then holds the final
  // keyframe's heading and height whatever the frame.
  bool wants_frames() const;
  // Forces a global relocalization on the next frame.
  void Relocalize();

  const LoadedRoute& route() const;
  int segment_count() const;
  RepeatState state() const;
  int segment() const;  // the current segment; -1 before the first localization

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace
