#include "retrace/route/route_loader.h"

#include <memory>

#include "src/route/brightness.h"

namespace retrace {
namespace {

// A schema-1 route stores no brightness: its thumbnails' grey levels
// are what its repeats compared frames with. A thumbnail that does not
// decode only costs exposure compensation (0 = unknown). Only the whole
// thumbnail's mean is kept: the upgrade to schema 2 at the first start
// stores that alone, and the route must fly the same at every start, so
// its ground level stays unknown as a schema 2-4 route's does.
Status ThumbnailMeans(const RouteReader& reader, std::vector<KeyframeMeta>* meta) {
  std::vector<std::uint8_t> jpeg;
  const std::int64_t camera_pixels = std::int64_t{reader.info().image_width} * reader.info().image_height;
  for (int k = 0; k < static_cast<int>(meta->size()); ++k) {
    Status status = reader.ReadThumbnail(k, &jpeg);
    if (!status.ok()) return status;
    double ground = 0;
    internal::ThumbnailBrightness(jpeg, camera_pixels, &(*meta)[k].mean_intensity, &ground);
  }
  return Status::Ok();
}

Status LoadFeatures(const std::shared_ptr<RouteReader>& reader, const std::string& path,
                    const RouteLoadOptions& options, LoadedRoute* route) {
  const int count = reader->keyframes();
  if (options.cache_keyframes > 0 && count > options.cache_keyframes) {
    return route->keyframes.Load(
        count, route->info.image_width, route->info.image_height,
        [reader, path](int k, FeatureSet* features) { return reader->ReadFeatures(k, features).WithContext(path); },
        options.cache_keyframes);
  }
  for (int k = 0; k < count; ++k) {
    FeatureSet features;
    Status status = reader->ReadFeatures(k, &features);
    if (status.ok()) status = route->keyframes.Add(std::move(features));
    if (!status.ok()) return status;
  }
  return Status::Ok();
}

// The stored index when it was made with the options asked for; else one
// built now and, where the file can be written, stored for next time.
Status LoadIndex(const RouteReader& reader, const std::string& path, const RouteLoadOptions& options,
                 LoadedRoute* route) {
  KeyframeIndexData stored;
  Status status = reader.ReadIndex(&stored);
  if (status.ok() && stored.options == options.index) {
    status = route->index.Restore(stored);
    if (status.ok()) return status;
  }
  if (status.code() == StatusCode::kCorruptData) {
    route->notes.push_back("the stored keyframe index was not used: " + status.message());
  } else if (status.ok()) {
    route->notes.push_back("the stored keyframe index was made with other options; built another");
  }
  status = route->index.Build(route->keyframes, options.index);
  if (!status.ok() || !options.cache_index) return status;
  KeyframeIndexData built;
  std::vector<double> means;
  for (const KeyframeMeta& m : route->meta) means.push_back(m.mean_intensity);
  Status cached = route->index.Export(&built);
  if (cached.ok()) cached = CacheRouteIndex(path, built, means);
  route->notes.push_back(cached.ok()
                             ? "built the keyframe index and stored it in the route for the next start"
                             : "built the keyframe index; could not store it in the route (" + cached.message() + ")");
  return Status::Ok();
}

// The cues are read when a repeat needs one. Here only whether there are
// any: a keyframe and its cue are committed in one transaction and a teach
// stores a cue for every keyframe or for none, so counting them (a scan of
// the whole table, 30 ms at 10 000 keyframes) would only slow the start; a
// missing or damaged cue is reported when it is read.
Status AttachHeadingCues(const std::shared_ptr<RouteReader>& reader, const std::string& path, LoadedRoute* route) {
  bool any = false;
  Status status = reader->HasHeadingCues(&any);
  if (!status.ok()) return status;
  if (!any) {
    route->notes.push_back(
        "the route stores no heading cues (taught before route schema 3, or without them): "
        "its repeats steer by features and sensors alone");
    return Status::Ok();
  }
  route->heading_cues = RouteHeadingCues([reader, path](int k, std::vector<std::uint8_t>* bytes) {
    return reader->ReadHeadingCue(k, bytes).WithContext(path);
  });
  return Status::Ok();
}

}  // namespace

Status RouteHeadingCues::Get(int keyframe, const ImageShiftOptions& options, const ImageCue** cue) const {
  *cue = nullptr;
  if (!SameCueLayout(options, cached_options_)) {
    cached_.clear();
    cached_options_ = options;
  }
  for (const auto& [k, cached] : cached_) {
    if (k == keyframe) {
      *cue = &cached;
      return Status::Ok();
    }
  }
  if (!available()) return Status::NotFound("the route stores no heading cues");
  std::vector<std::uint8_t> bytes;
  Status status = reader_(keyframe, &bytes);
  ImageCue decoded;
  if (status.ok()) status = DecodeImageCue(bytes, options, &decoded);
  if (!status.ok()) return status.WithContext("keyframe " + std::to_string(keyframe));
  if (cached_.size() >= kCached) cached_.pop_back();
  cached_.emplace_front(keyframe, std::move(decoded));
  *cue = &cached_.front().second;
  return Status::Ok();
}

Status RouteLoadOptions::Check() const {
  if (cache_keyframes != 0 && cache_keyframes < 4) {
    return Status::InvalidArgument("route loading: cache_keyframes must be 0 (all) or >= 4 (a window), got " +
                                   std::to_string(cache_keyframes));
  }
  Status status = index.Check();
  return status.ok() ? status : status.WithContext("route loading");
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
  if (!reader->checksummed()) {
    route->notes.push_back("route schema " + std::to_string(reader->schema_version()) +
                           " stores no checksums, so damage to the file would go unnoticed; teach the route "
                           "again to get them");
  }
  status = reader->ReadAllMeta(&route->meta);
  if (status.ok() && reader->schema_version() < 2) status = ThumbnailMeans(*reader, &route->meta);
  if (status.ok()) status = LoadFeatures(reader, path, options, route);
  if (status.ok() && options.build_index) status = LoadIndex(*reader, path, options, route);
  if (status.ok()) status = AttachHeadingCues(reader, path, route);
  return status.WithContext(path);
}

}  // namespace retrace
