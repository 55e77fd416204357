#pragma once

#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/keyframe_set.h"
#include "retrace/localization/segment_localizer.h"
#include "retrace/localization/sequential_localizer.h"

namespace retrace {

// Which segment of the route the vehicle is in, frame after frame
// (Algorithm 3, lines 4-11): the localizer scores a window of segments
// around the current one (or the whole route when asked), the sequential
// filter weighs that against where the vehicle was, and a hysteresis keeps
// boundary noise from moving the estimate backwards.
// Where the sequential filter's motion model comes from.
enum class MotionPrior {
  // sequential_options' fixed stay/advance split on every frame.
  kFixed,
  // How far the vehicle is expected to have moved on since the last frame:
  // the time covered over each segment's taught duration (the teach clock).
  // A fixed split is right at one camera rate and speed only: at 20 Hz a
  // segment lasts many frames, on a hand-held walk with a keyframe every
  // second frame it lasts two, and a split tuned for one holds the other
  // back (docs/teach_repeat.md). Frames without a known elapsed time, and
  // segments without a usable taught duration, use the fixed split.
  kTeachClock,
};

struct SegmentTrackerOptions {
  // How segments are scored. retrace's default is its inlier count with the
  // sequential filter; the paper's configuration is kMethodIII with
  // sequential = false.
  LocalizerOptions localizer = [] {
    LocalizerOptions o;
    o.method = LocalizationMethod::kInlierCount;
    return o;
  }();
  bool sequential = true;
  MotionPrior motion_prior = MotionPrior::kTeachClock;
  // The fixed split (kFixed, and kTeachClock where the clock is unknown).
  // At a 20 Hz camera the vehicle stays in its segment for many frames, so
  // the motion model favours staying (the localization eval, one query per
  // segment, uses SequentialOptions' own even split).
  SequentialOptions sequential_options = [] {
    SequentialOptions o;
    o.stay = 0.8;
    o.advance = 0.18;
    o.skip = 0.01;
    o.back = 0.01;
    return o;
  }();
  // Window of segments around the current one (Section 7: "segments 4, 5
  // and 6" when at 5, i.e. radius 1: 3-4 keyframes).
  int window_radius = 1;
  // With the filter the window is centred on the belief's peak, but never
  // more than this many segments from the last frame's centre. On a few
  // matches the belief flattens over the whole route, and its peak is then
  // anywhere: on a dusk flight (world seed 2, 5-7 matches a frame) the
  // window went from segment 2 to 55 and then 79 in two frames, and the
  // vehicle, tracking there, flew 10 m off (docs/simulator.md). In 40
  // flights in calm air and in wind the chosen segment never moved more
  // than 6 in a frame (in turns taught on the spot, where keyframes lie a
  // fraction of a second apart), and the teach clock moves the belief
  // about one a frame. A relocalization (a global search) is not bounded.
  // 0 = unbounded (the rule before this option).
  int max_window_shift = 10;
  // While tracking, the estimate moves back to an earlier segment only
  // after the localizer has preferred it this many frames in a row (a real
  // setback, such as the paper's collision, persists; boundary noise does
  // not).
  int backtrack_frames = 3;
  // A frame counts towards those only when the earlier segment's score
  // beats the current one's by more than this fraction of it. Where
  // neighbouring segments look alike (taught hovering or climbing on the
  // spot) their scores tie up to noise, and three frames of noise can undo
  // a move the reach test made. 0 = any lead counts (the rule before this
  // option). Either segment unscored: the frame counts. 0.25 slowed a
  // collision's recovery from 2.7 to 29.1 s (docs/simulator.md): off.
  double backtrack_margin = 0;
  // Height as evidence. Where a climb or descent was taught on the spot,
  // the views before and after it differ in height only, and appearance
  // cannot tell the segments apart; the altimeter can. Each candidate's
  // score is weighed by exp(-d^2 / 2 sigma^2), d the distance from the
  // vehicle's altitude (in the teach's terms) to the range of its two
  // keyframes' taught heights widened by `height_tolerance_m`, but by no
  // less than `height_floor`, so that clear appearance still overrules an
  // altimeter that is off. The tolerance keeps out the altitude loop's own
  // lag on a climb along a leg: its error lasts many frames, and the filter
  // would count it again every frame. Where the window's taught heights
  // are level every candidate is weighed alike and nothing changes.
  // height_sigma_m = 0: off, the default, as the paper (appearance alone).
  // 0.5 m took world seed 1 over its descent on the spot but turned the
  // demo's start-offset flight into a false finish: an altitude error that
  // lasts (a start 0.5 m high) is counted again every frame and walks the
  // belief to where the route is at that height (docs/simulator.md).
  double height_sigma_m = 0;
  static constexpr double kTriedHeightSigmaM = 0.5;  // what the measurements above used
  double height_tolerance_m = 0.3;
  double height_floor = 0.1;
  // Height as a veto only: a step back to an earlier segment is refused
  // while the altimeter (in the teach's terms) fits the current segment's
  // taught heights and not the earlier one's, each widened by
  // height_tolerance_m. It never touches the scores or the belief, so an
  // altitude error that lasts is not counted again every frame; and an
  // altimeter that fits neither segment (a start too high, a drift) vetoes
  // nothing. Off by default, as the paper (appearance alone).
  bool height_vetoes_steps_back = false;
  // Heading as evidence: a candidate whose segment was taught facing more
  // than heading_gate_deg from the compass (in the teach's terms) is
  // weighed by heading_floor. A segment faces the arc between its two
  // keyframes' headings, so a turn taught on the spot covers its turn. A
  // forward camera sees a place passed twice at different headings (a
  // route that crosses itself) as two different views, yet on a few
  // matches in changed light the scores can prefer the other pass: under
  // lighting, drawn route 2's tracker went from segment 34 (taught facing
  // 324 degrees) to 79 (72 degrees) and the vehicle was lost
  // (docs/simulator.md, "A compass gate"). While tracking, a move from a
  // segment within the gate to one beyond it is refused outright. 90
  // degrees leaves a start 45 degrees off in yaw with a compass 15 degrees
  // off well inside. 0 = off.
  double heading_gate_deg = 90;
  double heading_floor = 0.01;
  Status Check() const;
};

struct TrackedSegment {
  Status status;
  bool global = false;  // this frame scored the whole route (or the index's candidates)
  int segment = -1;     // the chosen segment; -1 when nothing matched
  // The localizer's scores over its candidates; `end_matches` and
  // `evidence` are the chosen segment's (the end keyframe's matches under
  // the size relation, whose sizes tell whether it has been reached).
  LocalizationResult localization;
  SegmentEvidence evidence;
};

class SegmentTracker {
 public:
  // `keyframes` and `index` (may be null: exhaustive global search) must
  // outlive the tracker.
  SegmentTracker(const KeyframeSet* keyframes, const KeyframeIndex* index, SegmentTrackerOptions options = {});
  ~SegmentTracker();
  SegmentTracker(SegmentTracker&&) noexcept;
  SegmentTracker& operator=(SegmentTracker&&) noexcept;

  // Forgets the past: a known start segment, or none (uniform belief).
  Status Start(std::optional<int> segment);
  // How long the teacher took over each segment (seconds, one per
  // segment), for MotionPrior::kTeachClock. Entries that are not finite
  // and > 0 (a crafted or clockless route) make that segment use the fixed
  // split.
  Status SetSegmentDurations(std::vector<double> seconds);
  // The taught altitude of each keyframe (metres, one per keyframe), for
  // height as evidence; a segment with an entry that is not finite is not
  // weighed.
  Status SetKeyframeHeights(std::vector<double> heights_m);
  // The taught compass heading of each keyframe (degrees), for heading as
  // evidence; a segment with an entry that is not finite is not weighed.
  Status SetKeyframeHeadings(std::vector<double> headings_deg);
  // One frame's features. `segment` is where the caller last placed the
  // vehicle (-1: unknown); `global` asks for the whole route regardless.
  // With the sequential filter the window is centred on the filter's
  // belief instead, which moves on while the caller's segment is kept.
  // `taught_seconds` is how much of the teacher's time the vehicle is
  // believed to have covered since the last frame (the elapsed time at the
  // teach pace; < 0 or not finite: unknown). One localization per frame,
  // except where the filter prefers a segment the global search did not
  // score: that one is scored on its own. `height_m` is the vehicle's
  // altitude in the teach's terms (the altimeter less its learnt offset;
  // not finite: unknown), `heading_deg` its compass heading likewise. The
  // result's scores stay the localizer's; height and heading weigh only
  // what the filter and the choice see.
  TrackedSegment Track(const FeatureSet& current, int segment, bool global, double taught_seconds = -1,
                       double height_m = std::numeric_limits<double>::quiet_NaN(),
                       double heading_deg = std::numeric_limits<double>::quiet_NaN());
  // The sequential filter's most likely segment (-1 without the filter or
  // before Start): where the window is centred, which may differ from the
  // estimate while a step back waits for its frames.
  int believed_segment() const;
  // The vehicle moved on to `segment` without the localizer saying so (its
  // end keyframe was reached): the belief starts there.
  void MoveTo(int segment);
  // The last Track's chosen segment's end keyframe matches through
  // Algorithm 1's chain (distance and RANSAC, no size relation), for a
  // caller that steers by them (RepeatOptions::steering). `current` must be
  // the features that Track was given. FailedPrecondition when it chose none.
  Status EndMatchesAnySize(const FeatureSet& current, std::vector<FilteredMatch>* matches);
  // ... and through Algorithm 2's distance and size stages only, before the
  // homography (SegmentLocalizer::LastEndMatchesBeforeHomography).
  Status EndMatchesBeforeHomography(const FeatureSet& current, std::vector<FilteredMatch>* matches);
  // ... and through the chain for `end` with another distance factor
  // (SegmentLocalizer::LastEndMatchesWithin).
  Status EndMatchesWithin(const FeatureSet& current, SegmentEnd end, double distance_factor,
                          std::vector<FilteredMatch>* matches);

 private:
  std::span<const double> ExpectedMoves(double taught_seconds);
  // One value per keyframe into `into`, or which count was wrong.
  Status SetPerKeyframe(std::vector<double> values, const char* what, std::vector<double>* into);
  // The localizer's scores weighed by height and heading evidence.
  const std::vector<double>& Weigh(const LocalizationResult& result, double height_m, double heading_deg);
  // The altitude lies within segment s's taught heights widened by the
  // tolerance; false when either height is unknown.
  bool HeightFits(int segment, double height_m) const;
  bool HeightVetoes(int from, int to, double height_m) const;
  bool HeadingVetoes(int from, int to, double heading_deg) const;
  bool ClearlyBetter(const LocalizationResult& result, const std::vector<double>& scores, int earlier,
                     int current) const;
  // The belief's peak within max_window_shift of the last centre, or
  // `segment` without the filter.
  int WindowCentre(int segment) const;
  // The scored segment the belief puts highest (the belief itself may
  // prefer one beyond the window, where it is not trusted).
  int MostBelievedOf(const std::vector<int>& candidates) const;
  Status ReadChosen(const FeatureSet& current, bool scored, TrackedSegment* tracked);

  const KeyframeSet* keyframes_;
  SegmentTrackerOptions options_;
  SegmentLocalizer localizer_;
  SequentialLocalizer sequential_;
  std::vector<double> moves_per_second_;   // 1 / taught duration, NaN where unusable; empty: no teach clock
  std::vector<double> expected_moves_;     // this frame's, per segment
  std::vector<double> keyframe_heights_;   // empty: no height evidence
  std::vector<double> keyframe_headings_;  // empty: no heading evidence
  std::vector<double> weighed_scores_;     // this frame's, per candidate
  int backtrack_votes_ = 0;
  int chosen_ = -1;  // the last Track's choice
  int centre_ = -1;  // the last window's centre (-1: none, or after a global search that chose nothing)
};

}  // namespace retrace
