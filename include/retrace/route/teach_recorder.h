#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/core/telemetry.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/heading/image_shift.h"
#include "retrace/localization/difference_rate.h"
#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/match_filter.h"
#include "retrace/route/route_store.h"

namespace retrace {

// Keyframe selection. The seed paper chooses references so that successive
// ones differ enough for localization (Section 4.4.2) without saying how;
// retrace adds a keyframe when any of these says so:
struct TeachOptions {
  FeatureExtractorOptions extractor;
  // The fraction of the last keyframe's features still matched by the
  // current frame (Algorithm 2 with the size relation of the segment's
  // start: distance filter, current >= keyframe size, RANSAC) falls below
  // this. The distance filter alone keeps only the best ~10 % of matches,
  // so the fraction is small even between similar frames: on the synthetic
  // zoom flight of the tests 0.1 gives a keyframe every few frames; on the
  // hand-held gardens-point walk (large steps between frames) consecutive
  // frames keep 1-10 %, so nearly every frame becomes one. 0 = off.
  double min_match_fraction = 0.1;
  // The difference rate D (Eq. 11) between the last keyframe and the frame
  // falls below this. Off (0) by default: D of natural images stays above
  // 0.9 even between unrelated places, so it is a poor trigger on its own.
  double min_difference_rate = 0;
  // Every n-th frame regardless; 0 = off.
  int every_n_frames = 0;
  // The altimeter reads at least this far from the last keyframe's height
  // (0 = off, the default). Repeat flies each segment at a height taken
  // from its two keyframes (SensorTargetOptions), and a climb on the spot
  // barely changes what the camera matches, so a leg and the climb at its
  // end can make one segment, flown at their mean height. On a drawn route
  // that put the vehicle 0.8 m below the next keyframe, which then looked
  // unreached, and the turn after it came 6.5 m late; with 0.5 m (ten times
  // the simulator's altimeter noise) it came 2 m late. It stays off because
  // repeat cannot yet tell when a keyframe at the top of a climb on the
  // spot is reached (the sizes do not change there): over five drawn
  // routes it helped two flights and cost three (docs/simulator.md, "A
  // keyframe at every half metre of height").
  double max_height_change_m = 0;
  MatchFilterOptions filter;
  DifferenceRateOptions difference;
  // JPEG thumbnails for `retrace inspect`; about 4 KB each at 160 px.
  bool thumbnails = true;
  int thumbnail_width = 160;
  int thumbnail_quality = 75;
  // Finish() builds the route's keyframe index and stores it with the
  // route, so that a repeat starts without training it (RouteLoadOptions).
  // `index` should be the one repeat will use (the Navigator sees to it).
  bool store_index = true;
  KeyframeIndexOptions index;
  // Each keyframe's whole-image heading cue (heading/heading_cue.h), stored
  // with it so that a repeat can check its heading against the keyframe's
  // whole view for 0.5-0.8 ms a comparison (docs/teach_repeat.md): about
  // 32 KB a keyframe at 640x360. `heading_cue` should be the cue options
  // repeat will use (the Navigator sees to it); it carries no NCC term.
  bool store_heading_cue = true;
  ImageShiftOptions heading_cue;
  Status Check() const;
};

struct TeachStep {
  Status status;  // not OK: the frame was refused; the route is intact
  bool keyframe_added = false;
  int keyframe_index = -1;  // when added
  int features = 0;
  double match_fraction = 1;  // against the last keyframe (1 for the first frame)
  double difference_rate = 1;
  const char* reason = "";  // why a keyframe was added: "first", "matches", "difference", "every-n", "height", "end"
  double milliseconds = 0;
};

// What a keyframe stores beside its features, made from its image alone:
// the inspection thumbnail, the brightness repeat compensates towards, the
// whole-image heading cue. Making them is most of a keyframe's cost (the
// cue alone about 140 ms at 2592x1944).
struct KeyframeParts {
  Status status;  // not OK: the keyframe cannot be stored with these options
  std::vector<std::uint8_t> thumbnail_jpeg;
  double mean_intensity = 0;
  double ground_intensity = 0;
  std::vector<std::uint8_t> heading_cue;
};

// What a teach needs of a frame before the recorder's state is consulted:
// its features and its difference-rate thumbnail, and, once the recorder
// has decided to keep it, its KeyframeParts. Extraction is the costly part
// of a frame (about 0.2 s at 4095x1024), so a caller that guards the
// recorder with a lock (the Navigator) prepares frames outside it.
struct TeachFrame {
  Status status;  // not OK: the frame cannot be taught (Offer() refuses it with this)
  cv::Mat image;  // 8-bit grey, as offered (a header: the caller's pixels)
  FeatureSet features;
  cv::Mat difference_thumbnail;
  std::optional<KeyframeParts> keyframe;  // made by PrepareKeyframe(); else Record() makes them
};

// Makes TeachFrames the way a TeachRecorder with the same options would.
// Not thread-safe: one per thread that prepares frames.
class TeachFramePreparer {
 public:
  TeachFramePreparer() = default;
  explicit TeachFramePreparer(const TeachOptions& options) : options_(options), extractor_(options.extractor) {}
  // Reuses *frame's buffers.
  void Prepare(const cv::Mat& image, TeachFrame* frame);
  // The parts of a frame the recorder decided to keep (TeachRecorder::Decide).
  void PrepareKeyframe(TeachFrame* frame) const;

 private:
  TeachOptions options_;
  FeatureExtractor extractor_;
};

// Records a route while the pilot flies it: offer every frame with its
// telemetry; keyframes are chosen and committed one transaction each, so a
// crash loses at most the frames since the last keyframe. Not thread-safe.
class TeachRecorder {
 public:
  TeachRecorder();
  ~TeachRecorder();
  TeachRecorder(TeachRecorder&&) noexcept;
  TeachRecorder& operator=(TeachRecorder&&) noexcept;

  // `info.metadata` is kept; the resolution and options come from the first
  // frame and `options`.
  Status Start(const std::string& path, const TeachOptions& options, RouteInfo info = {}, bool overwrite = false);
  TeachStep Offer(const cv::Mat& image, const Telemetry& telemetry);
  // Offer() in two steps, for a frame prepared by a TeachFramePreparer made
  // with this teach's options, so that a caller can make a keyframe's parts
  // between them: Decide() says whether the frame is to be kept (a reason
  // in the step) and changes nothing; Record() then takes that decision,
  // for the same frame, with nothing else offered in between. `frame.image`
  // is copied where it is kept.
  TeachStep Decide(const TeachFrame& frame, const Telemetry& telemetry);
  TeachStep Record(const TeachFrame& frame, const Telemetry& telemetry, TeachStep decided);
  // Commits the last frame as the route's final keyframe (the end of the
  // last segment) unless it already is one, stores the keyframe index and
  // closes the file. An index that cannot be built or stored does not fail
  // the teach: the first repeat builds it.
  Status Finish();
  int keyframes() const;
  int frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace
