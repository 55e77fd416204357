#include "retrace/route/route_loader.h"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "retrace/core/jpeg.h"

namespace retrace {
namespace {

namespace fs = std::filesystem;

// A route of `count` keyframes without features, each with its telemetry and
// a flat thumbnail of grey level 40 + 10 k.
std::string WriteRoute(int count) {
  const std::string path =
      (fs::temp_directory_path() / ("retrace_loader_" + std::to_string(getpid()) + ".route")).string();
  fs::remove(path);
  RouteInfo info;
  info.image_width = 640;
  info.image_height = 480;
  RouteWriter writer;
  EXPECT_TRUE(writer.Create(path, info).ok());
  for (int k = 0; k < count; ++k) {
    KeyframeRecord record;
    record.timestamp = 0.5 * k;
    record.heading_deg = 10.0 * k;
    record.altitude_m = 1.0 + 0.1 * k;
    record.features.image_width = 640;
    record.features.image_height = 480;
    EXPECT_TRUE(EncodeJpeg(cv::Mat(24, 32, CV_8U, cv::Scalar(40 + 10 * k)), 90, &record.thumbnail_jpeg).ok());
    EXPECT_TRUE(writer.Append(record).ok());
  }
  EXPECT_TRUE(writer.Close().ok());
  return path;
}

TEST(LoadRoute, KeepsOneMetaRecordPerKeyframe) {
  const std::string path = WriteRoute(6);
  for (int cache : {0, 4}) {
    RouteLoadOptions options;
    options.cache_keyframes = cache;
    LoadedRoute route;
    ASSERT_TRUE(LoadRoute(path, &route, options).ok());
    ASSERT_EQ(route.size(), 6);
    ASSERT_EQ(route.meta.size(), 6u);
    EXPECT_EQ(route.keyframes.on_demand(), cache > 0);
    for (int k = 0; k < 6; ++k) {
      EXPECT_DOUBLE_EQ(route.meta[k].timestamp, 0.5 * k);
      EXPECT_DOUBLE_EQ(route.meta[k].heading_deg, 10.0 * k);
      EXPECT_DOUBLE_EQ(route.meta[k].altitude_m, 1.0 + 0.1 * k);
      EXPECT_NEAR(route.meta[k].mean_intensity, 40 + 10 * k, 1.0) << "keyframe " << k;
    }
  }
  fs::remove(path);
}

TEST(LoadRoute, ExplainsWhyARouteCannotBeRepeated) {
  LoadedRoute route;
  EXPECT_EQ(LoadRoute("/nonexistent/route.db", &route).code(), StatusCode::kNotFound);
  const std::string path = WriteRoute(1);
  const Status status = LoadRoute(path, &route);
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(status.message().find("at least 2"), std::string::npos);
  RouteLoadOptions tiny;
  tiny.cache_keyframes = 2;
  EXPECT_NE(LoadRoute(path, &route, tiny).message().find("cache_keyframes"), std::string::npos);
  fs::remove(path);
}

}  // namespace
}  // namespace retrace
