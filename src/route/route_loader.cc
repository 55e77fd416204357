#include "retrace/route/route_loader.h"

#include <memory>

#include <opencv2/core.hpp>

#include "retrace/core/jpeg.h"

namespace retrace {
namespace {

// A thumbnail that does not decode only costs exposure compensation.
double ThumbnailMean(const std::vector<std::uint8_t>& jpeg) {
  cv::Mat thumbnail;
  if (jpeg.empty() || !DecodeJpeg(jpeg, &thumbnail).ok()) return 0;
  return cv::mean(thumbnail)[0];
}

}  // namespace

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
  route->meta.reserve(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    KeyframeRecord record;
    status = reader->Read(k, &record);
    if (!status.ok()) return status.WithContext(path);
    route->meta.push_back(
        {record.timestamp, record.heading_deg, record.altitude_m, ThumbnailMean(record.thumbnail_jpeg)});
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

}  // namespace retrace
