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
  if (min_match_fraction == 0 && min_difference_rate == 0 && every_n_frames == 0) {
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
// else the frame's (internal::ThumbnailMeanIntensity).
double MeanIntensity(const cv::Mat& image, const std::vector<std::uint8_t>& thumbnail_jpeg) {
  double mean = 0;
  const auto pixels = static_cast<std::int64_t>(image.total());
  return internal::ThumbnailMeanIntensity(thumbnail_jpeg, pixels, &mean) ? mean : cv::mean(image)[0];
}

}  // namespace

struct TeachRecorder::Impl {
  TeachOptions options;
  RouteInfo info;
  std::string path;
  RouteWriter writer;
  FeatureExtractor extractor;
  bool started = false;
  bool overwrite_ok = false;
  int frames = 0;
  int frames_since_keyframe = 0;
  // The last keyframe, for selection.
  FeatureSet keyframe;
  HammingMatcher keyframe_matcher;
  cv::Mat keyframe_thumbnail;
  // The last frame offered, which Finish() commits as the route's end.
  FeatureSet last;
  cv::Mat last_image;
  cv::Mat last_thumbnail;  // its difference-rate thumbnail
  Telemetry last_telemetry;
  bool last_is_keyframe = false;
  std::vector<BestTwoMatch> nearest;
  std::vector<FilteredMatch> survivors;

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

  Status Commit(const FeatureSet& features, const cv::Mat& image, const Telemetry& telemetry,
                const cv::Mat& thumbnail) {
    KeyframeRecord record;
    record.timestamp = telemetry.timestamp;
    record.heading_deg = telemetry.heading_deg;
    record.altitude_m = telemetry.altitude_m;
    record.features = features;
    if (options.thumbnails) {
      cv::Mat small;
      const double scale = static_cast<double>(options.thumbnail_width) / image.cols;
      cv::resize(image, small, {}, scale, scale, cv::INTER_AREA);
      Status encoded = EncodeJpeg(small, options.thumbnail_quality, &record.thumbnail_jpeg);
      if (!encoded.ok()) return encoded.WithContext("teach: keyframe thumbnail");
    }
    record.mean_intensity = MeanIntensity(image, record.thumbnail_jpeg);
    if (options.store_heading_cue) {
      ImageCue cue;
      Status made = MakeImageCue(image, options.heading_cue, &cue);
      if (made.ok()) made = EncodeImageCue(cue, options.heading_cue, &record.heading_cue);
      if (!made.ok()) {
        return made.WithContext("teach: keyframe heading cue (TeachOptions::store_heading_cue off teaches "
                                "without one)");
      }
    }
    Status status = writer.Append(record);
    if (!status.ok()) return status;
    keyframe = features;
    keyframe_matcher.SetTrain(keyframe.descriptors);
    keyframe_thumbnail = thumbnail;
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

Status TeachRecorder::Start(const std::string& path, const TeachOptions& options, RouteInfo info,
                            bool overwrite) {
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
  impl_->extractor = FeatureExtractor(options.extractor);
  impl_->overwrite_ok = overwrite;
  impl_->started = true;
  return Status::Ok();
}

TeachStep TeachRecorder::Offer(const cv::Mat& image, const Telemetry& telemetry) {
  const auto start = std::chrono::steady_clock::now();
  TeachStep step;
  Impl& impl = *impl_;
  if (!impl.started) {
    step.status = Status::FailedPrecondition("teach: Start() was not called");
    return step;
  }
  if (!std::isfinite(telemetry.timestamp) || !std::isfinite(telemetry.heading_deg) ||
      !std::isfinite(telemetry.altitude_m)) {
    step.status = Status::InvalidArgument(
        "teach: frame " + std::to_string(impl.frames) +
        " has non-finite telemetry (timestamp, heading or altitude is NaN/inf); frame skipped");
    return step;
  }
  if (impl.frames > 0 && telemetry.timestamp < impl.last_telemetry.timestamp) {
    step.status = Status::InvalidArgument("teach: frame " + std::to_string(impl.frames) +
                                          " has a timestamp earlier than the frame before; frame skipped");
    return step;
  }
  Status status = CheckImage8U(image, 1, 1, "teach frame");
  if (!status.ok()) {
    step.status = status;
    return step;
  }
  if (impl.writer.keyframes() > 0 &&
      (image.cols != impl.info.image_width || image.rows != impl.info.image_height)) {
    step.status = Status::InvalidArgument(
        "teach: frame " + std::to_string(impl.frames) + " is " + std::to_string(image.cols) + "x" +
        std::to_string(image.rows) + " but the route is " + std::to_string(impl.info.image_width) +
        "x" + std::to_string(impl.info.image_height) + "; frame skipped");
    return step;
  }
  FeatureSet features;
  const ExtractionStats extraction = impl.extractor.Extract(image, &features);
  if (!extraction.status.ok()) {
    step.status = extraction.status;
    return step;
  }
  step.features = static_cast<int>(features.size());
  cv::Mat thumbnail;
  status = MakeDifferenceThumbnail(image, impl.options.difference, &thumbnail);
  if (!status.ok()) {
    step.status = status;
    return step;
  }
  if (impl.writer.keyframes() == 0) {
    impl.info.image_width = image.cols;
    impl.info.image_height = image.rows;
    status = impl.writer.Create(impl.path, impl.info, impl.overwrite_ok);
    if (!status.ok()) {
      step.status = status;
      return step;
    }
    step.reason = "first";
  } else {
    impl.keyframe_matcher.MatchBestTwo(features.descriptors, &impl.nearest);
    const MatchFilterStats stats = FilterMatches(features, impl.keyframe, impl.nearest, SegmentEnd::kStart,
                                                 impl.options.filter, &impl.survivors);
    step.match_fraction = impl.keyframe.empty() ? 0.0
                                                : static_cast<double>(stats.after_ransac) /
                                                      static_cast<double>(impl.keyframe.size());
    step.difference_rate = DifferenceRate(impl.keyframe_thumbnail, thumbnail);
    ++impl.frames_since_keyframe;
    if (impl.options.min_match_fraction > 0 && step.match_fraction < impl.options.min_match_fraction) {
      step.reason = "matches";
    } else if (impl.options.min_difference_rate > 0 &&
               step.difference_rate < impl.options.min_difference_rate) {
      step.reason = "difference";
    } else if (impl.options.every_n_frames > 0 &&
               impl.frames_since_keyframe >= impl.options.every_n_frames) {
      step.reason = "every-n";
    }
  }
  if (*step.reason != '\0') {
    status = impl.Commit(features, image, telemetry, thumbnail);
    if (!status.ok()) {
      step.status = status;
      step.reason = "";
      return step;
    }
    step.keyframe_added = true;
    step.keyframe_index = impl.writer.keyframes() - 1;
  }
  impl.last = std::move(features);
  impl.last_image = image.clone();
  impl.last_thumbnail = thumbnail;
  impl.last_telemetry = telemetry;
  impl.last_is_keyframe = step.keyframe_added;
  ++impl.frames;
  step.milliseconds =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return step;
}

Status TeachRecorder::Finish() {
  Impl& impl = *impl_;
  if (!impl.started) return Status::FailedPrecondition("teach: Start() was not called");
  impl.started = false;
  Status status = Status::Ok();
  if (impl.writer.keyframes() > 0 && !impl.last_is_keyframe) {
    status = impl.Commit(impl.last, impl.last_image, impl.last_telemetry, impl.last_thumbnail);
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
