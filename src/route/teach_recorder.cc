#include "retrace/route/teach_recorder.h"

#include <chrono>
#include <cmath>
#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "retrace/core/image.h"
#include "retrace/core/jpeg.h"
#include "retrace/heading/heading_cue.h"
#include "retrace/matching/hamming_matcher.h"
#include "retrace/route/route_loader.h"
#include "src/route/brightness.h"

namespace retrace {

Status TeachOptions::Check() const {
  Status status = extractor.Check();
  if (!status.ok()) return status.WithContext("teach");
  status = filter.Check();
  if (!status.ok()) return status.WithContext("teach");
  status = difference.Check();
  if (!status.ok()) return status.WithContext("teach");
  if (!(min_match_fraction >= 0 && min_match_fraction <= 1)) {
    return Status::InvalidArgument("teach: min_match_fraction must be in [0, 1]");
  }
  if (!(min_difference_rate >= 0 && min_difference_rate <= 1)) {
    return Status::InvalidArgument("teach: min_difference_rate must be in [0, 1]");
  }
  if (every_n_frames < 0) return Status::InvalidArgument("teach: every_n_frames must be >= 0");
  if (!(max_height_change_m >= 0) || !std::isfinite(max_height_change_m)) {
    return Status::InvalidArgument("teach: max_height_change_m must be a finite number >= 0 (0 = off)");
  }
  if (min_match_fraction == 0 && min_difference_rate == 0 && every_n_frames == 0 && max_height_change_m == 0) {
    return Status::InvalidArgument("teach: every keyframe trigger is off; only the first and last frame would be kept");
  }
  if (thumbnails && (thumbnail_width < 16 || thumbnail_quality < 1 || thumbnail_quality > 100)) {
    return Status::InvalidArgument("teach: thumbnail_width must be >= 16 and quality in [1, 100]");
  }
  status = index.Check();
  if (!status.ok()) return status.WithContext("teach");
  if (store_heading_cue) {
    status = heading_cue.Check();
    if (!status.ok()) return status.WithContext("teach: heading_cue");
    if (heading_cue.ncc_weight > 0) {
      return Status::InvalidArgument("teach: heading_cue.ncc_weight must be 0 (a stored cue carries no NCC term)");
    }
  }
  return Status::Ok();
}

namespace {

// The brightness a repeat compares frames with: the stored thumbnail's,
// else the frame's (internal::ThumbnailBrightness).
void Brightness(const cv::Mat& image, const std::vector<std::uint8_t>& thumbnail_jpeg, KeyframeParts* parts) {
  const auto pixels = static_cast<std::int64_t>(image.total());
  if (internal::ThumbnailBrightness(thumbnail_jpeg, pixels, &parts->mean_intensity, &parts->ground_intensity)) return;
  parts->mean_intensity = cv::mean(image)[0];
  parts->ground_intensity = GroundIntensity(image);
}

// A keyframe's stored parts besides its features (TeachOptions' thumbnail
// and heading cue).
KeyframeParts MakeKeyframeParts(const cv::Mat& image, const TeachOptions& options) {
  KeyframeParts parts;
  if (options.thumbnails) {
    cv::Mat small;
    const double scale = static_cast<double>(options.thumbnail_width) / image.cols;
    cv::resize(image, small, {}, scale, scale, cv::INTER_AREA);
    parts.status = EncodeJpeg(small, options.thumbnail_quality, &parts.thumbnail_jpeg);
    if (!parts.status.ok()) {
      parts.status = parts.status.WithContext("teach: keyframe thumbnail");
      return parts;
    }
  }
  Brightness(image, parts.thumbnail_jpeg, &parts);
  if (options.store_heading_cue) {
    ImageCue cue;
    parts.status = MakeImageCue(image, options.heading_cue, &cue);
    if (parts.status.ok()) parts.status = EncodeImageCue(cue, options.heading_cue, &parts.heading_cue);
    if (!parts.status.ok()) {
      parts.status = parts.status.WithContext(
          "teach: keyframe heading cue (TeachOptions::store_heading_cue off teaches without one)");
    }
  }
  return parts;
}

}  // namespace

struct TeachRecorder::Impl {
  TeachOptions options;
  RouteInfo info;
  std::string path;
  RouteWriter writer;
  TeachFramePreparer preparer;  // for Offer(image)
  TeachFrame prepared;          // its buffers, kept from frame to frame
  bool started = false;
  bool overwrite_ok = false;
  int frames = 0;
  int frames_since_keyframe = 0;
  // The last keyframe, for selection.
  FeatureSet keyframe;
  HammingMatcher keyframe_matcher;
  cv::Mat keyframe_thumbnail;
  double keyframe_altitude_m = 0;
  // The last frame offered, which Finish() commits as the route's end.
  FeatureSet last;
  cv::Mat last_image;
  cv::Mat last_thumbnail;  // its difference-rate thumbnail
  Telemetry last_telemetry;
  bool last_is_keyframe = false;
  std::vector<BestTwoMatch> nearest;
  std::vector<FilteredMatch> survivors;

  Status CheckFrame(const TeachFrame& frame, const Telemetry& telemetry) const;
  const char* KeyframeReason(const TeachFrame& frame, const Telemetry& telemetry, TeachStep* step);

  // The keyframe index over the keyframes as stored, in the route (best
  // effort: see Finish()).
  void StoreIndex() {
    RouteLoadOptions load;
    load.index = options.index;
    load.cache_index = false;  // the writer holds the file; it stores the index itself
    LoadedRoute route;
    KeyframeIndexData index;
    if (LoadRoute(path, &route, load).ok() && route.index.Export(&index).ok()) writer.WriteIndex(index);
  }

  Status Commit(const FeatureSet& features, const Telemetry& telemetry, const cv::Mat& thumbnail,
                const KeyframeParts& parts) {
    if (!parts.status.ok()) return parts.status;
    KeyframeRecord record;
    record.timestamp = telemetry.timestamp;
    record.heading_deg = telemetry.heading_deg;
    record.altitude_m = telemetry.altitude_m;
    record.features = features;
    record.thumbnail_jpeg = parts.thumbnail_jpeg;
    record.mean_intensity = parts.mean_intensity;
    record.ground_intensity = parts.ground_intensity;
    record.heading_cue = parts.heading_cue;
    Status status = writer.Append(record);
    if (!status.ok()) return status;
    keyframe = features;
    keyframe_matcher.SetTrain(keyframe.descriptors);
    thumbnail.copyTo(keyframe_thumbnail);  // the caller's buffer is reused for the next frame
    keyframe_altitude_m = telemetry.altitude_m;
    frames_since_keyframe = 0;
    return Status::Ok();
  }
};

TeachRecorder::TeachRecorder() : impl_(std::make_unique<Impl>()) {}
TeachRecorder::~TeachRecorder() = default;
TeachRecorder::TeachRecorder(TeachRecorder&&) noexcept = default;
TeachRecorder& TeachRecorder::operator=(TeachRecorder&&) noexcept = default;
int TeachRecorder::keyframes() const { return impl_->writer.keyframes(); }
int TeachRecorder::frames() const { return impl_->frames; }

Status TeachRecorder::Start(const std::string& path, const TeachOptions& options, RouteInfo info, bool overwrite) {
  Status status = options.Check();
  if (!status.ok()) return status;
  if (impl_->started) return Status::FailedPrecondition("teach: already recording " + impl_->path);
  // The file is taken now, not at the first keyframe: a second teach into
  // it fails here, at once, instead of on every frame of its flight.
  status = impl_->writer.Reserve(path, overwrite);
  if (!status.ok()) return status;
  impl_->options = options;
  impl_->info = std::move(info);
  impl_->info.extractor = options.extractor;
  impl_->path = path;
  impl_->preparer = TeachFramePreparer(options);
  impl_->overwrite_ok = overwrite;
  impl_->started = true;
  return Status::Ok();
}

void TeachFramePreparer::Prepare(const cv::Mat& image, TeachFrame* frame) {
  frame->image = image;
  frame->keyframe.reset();
  frame->status = CheckImage8U(image, 1, 1, "teach frame");
  if (!frame->status.ok()) return;
  frame->status = extractor_.Extract(image, &frame->features).status;
  if (frame->status.ok()) {
    frame->status = MakeDifferenceThumbnail(image, options_.difference, &frame->difference_thumbnail);
  }
}

void TeachFramePreparer::PrepareKeyframe(TeachFrame* frame) const {
  frame->keyframe = MakeKeyframeParts(frame->image, options_);
}

TeachStep TeachRecorder::Offer(const cv::Mat& image, const Telemetry& telemetry) {
  const auto start = std::chrono::steady_clock::now();
  Impl& impl = *impl_;
  impl.preparer.Prepare(image, &impl.prepared);
  TeachStep step = Record(impl.prepared, telemetry, Decide(impl.prepared, telemetry));
  step.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return step;
}

Status TeachRecorder::Impl::CheckFrame(const TeachFrame& frame, const Telemetry& telemetry) const {
  if (!started) return Status::FailedPrecondition("teach: Start() was not called");
  if (!std::isfinite(telemetry.timestamp) || !std::isfinite(telemetry.heading_deg) ||
      !std::isfinite(telemetry.altitude_m)) {
    return Status::InvalidArgument(
        "teach: frame " + std::to_string(frames) +
        " has non-finite telemetry (timestamp, heading or altitude is NaN/inf); frame skipped");
  }
  if (frames > 0 && telemetry.timestamp < last_telemetry.timestamp) {
    return Status::InvalidArgument("teach: frame " + std::to_string(frames) +
                                   " has a timestamp earlier than the frame before; frame skipped");
  }
  if (!frame.status.ok()) return frame.status;
  const cv::Mat& image = frame.image;
  if (writer.keyframes() > 0 && (image.cols != info.image_width || image.rows != info.image_height)) {
    return Status::InvalidArgument("teach: frame " + std::to_string(frames) + " is " + std::to_string(image.cols) +
                                   "x" + std::to_string(image.rows) + " but the route is " +
                                   std::to_string(info.image_width) + "x" + std::to_string(info.image_height) +
                                   "; frame skipped");
  }
  return Status::Ok();
}

// Why this frame should become a keyframe ("" if it should not); fills the
// step's comparison with the last keyframe.
const char* TeachRecorder::Impl::KeyframeReason(const TeachFrame& frame, const Telemetry& telemetry, TeachStep* step) {
  if (writer.keyframes() == 0) return "first";
  keyframe_matcher.MatchBestTwo(frame.features.descriptors, &nearest);
  const MatchFilterStats stats =
      FilterMatches(frame.features, keyframe, nearest, SegmentEnd::kStart, options.filter, &survivors);
  step->match_fraction =
      keyframe.empty() ? 0.0 : static_cast<double>(stats.after_ransac) / static_cast<double>(keyframe.size());
  step->difference_rate = DifferenceRate(keyframe_thumbnail, frame.difference_thumbnail);
  if (options.min_match_fraction > 0 && step->match_fraction < options.min_match_fraction) return "matches";
  if (options.min_difference_rate > 0 && step->difference_rate < options.min_difference_rate) return "difference";
  if (options.every_n_frames > 0 && frames_since_keyframe + 1 >= options.every_n_frames) return "every-n";
  if (options.max_height_change_m > 0 &&
      std::abs(telemetry.altitude_m - keyframe_altitude_m) >= options.max_height_change_m) {
    return "height";
  }
  return "";
}

TeachStep TeachRecorder::Decide(const TeachFrame& frame, const Telemetry& telemetry) {
  TeachStep step;
  Impl& impl = *impl_;
  step.status = impl.CheckFrame(frame, telemetry);
  if (!step.status.ok()) return step;
  step.features = static_cast<int>(frame.features.size());
  step.reason = impl.KeyframeReason(frame, telemetry, &step);
  return step;
}

TeachStep TeachRecorder::Record(const TeachFrame& frame, const Telemetry& telemetry, TeachStep step) {
  const auto start = std::chrono::steady_clock::now();
  Impl& impl = *impl_;
  if (!step.status.ok()) return step;
  const cv::Mat& image = frame.image;
  if (impl.writer.keyframes() == 0) {
    impl.info.image_width = image.cols;
    impl.info.image_height = image.rows;
    step.status = impl.writer.Create(impl.path, impl.info, impl.overwrite_ok);
    if (!step.status.ok()) return step;
  }
  ++impl.frames_since_keyframe;
  if (*step.reason != '\0') {
    KeyframeParts made;  // unless prepared
    if (!frame.keyframe) made = MakeKeyframeParts(image, impl.options);
    step.status =
        impl.Commit(frame.features, telemetry, frame.difference_thumbnail, frame.keyframe ? *frame.keyframe : made);
    if (!step.status.ok()) {
      step.reason = "";
      return step;
    }
    step.keyframe_added = true;
    step.keyframe_index = impl.writer.keyframes() - 1;
  }
  impl.last = frame.features;
  image.copyTo(impl.last_image);
  frame.difference_thumbnail.copyTo(impl.last_thumbnail);
  impl.last_telemetry = telemetry;
  impl.last_is_keyframe = step.keyframe_added;
  ++impl.frames;
  step.milliseconds = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return step;
}

Status TeachRecorder::Finish() {
  Impl& impl = *impl_;
  if (!impl.started) return Status::FailedPrecondition("teach: Start() was not called");
  impl.started = false;
  Status status = Status::Ok();
  if (impl.writer.keyframes() > 0 && !impl.last_is_keyframe) {
    status = impl.Commit(impl.last, impl.last_telemetry, impl.last_thumbnail,
                         MakeKeyframeParts(impl.last_image, impl.options));
  }
  const int keyframes = impl.writer.keyframes();
  if (status.ok() && keyframes >= 2 && impl.options.store_index) impl.StoreIndex();
  Status closed = impl.writer.Close();
  if (!status.ok()) return status;
  if (!closed.ok()) return closed;
  if (keyframes < 2) {
    return Status::FailedPrecondition("teach: the route has " + std::to_string(keyframes) +
                                      " keyframe(s); repeat needs at least 2 (fly further)");
  }
  return Status::Ok();
}

}  // namespace retrace
