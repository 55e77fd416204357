#include "retrace/route/teach_recorder.h"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "src/testing/synthetic_flight.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

namespace fs = std::filesystem;

class Teach : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = testing::LoadOpenCvSample("graf1.png");
    if (scene_.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
    path_ = (fs::temp_directory_path() / ("retrace_teach_" + std::to_string(getpid()) + "_" +
                                          ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".route"))
                .string();
    fs::remove(path_);
  }
  void TearDown() override {
    if (!path_.empty()) fs::remove(path_);
  }
  cv::Mat Frame(int i) { return testing::FlightFrame(scene_, i, {640, 480}, 0.02); }
  cv::Mat scene_;
  std::string path_;
};

TEST_F(Teach, ChoosesKeyframesAsTheViewChangesAndEndsWithTheLastFrame) {
  TeachRecorder teach;
  RouteInfo info;
  info.metadata["test"] = "zoom flight";
  ASSERT_TRUE(teach.Start(path_, TeachOptions{}, info).ok());
  int added = 0;
  for (int i = 0; i < 40; ++i) {
    const TeachStep step = teach.Offer(Frame(i), {0.05 * i, 90.0, 2.0 + 0.01 * i});
    ASSERT_TRUE(step.status.ok()) << step.status.ToString();
    if (i == 0) {
      EXPECT_TRUE(step.keyframe_added);
      EXPECT_STREQ(step.reason, "first");
    } else {
      EXPECT_LE(step.match_fraction, 1.0);
    }
    added += step.keyframe_added ? 1 : 0;
  }
  ASSERT_TRUE(teach.Finish().ok());
  EXPECT_GE(added, 3);
  EXPECT_LT(added, 30) << "a keyframe on almost every frame: selection does not work";
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.keyframes(), teach.keyframes());
  EXPECT_EQ(reader.info().metadata.at("test"), "zoom flight");
  KeyframeRecord last;
  ASSERT_TRUE(reader.Read(reader.keyframes() - 1, &last).ok());
  EXPECT_DOUBLE_EQ(last.timestamp, 0.05 * 39) << "the last frame closes the route";
  EXPECT_FALSE(last.thumbnail_jpeg.empty());
  EXPECT_GT(last.features.size(), 100u);
}

TEST_F(Teach, EveryNFramesWhenAsked) {
  TeachOptions options;
  options.min_match_fraction = 0;
  options.every_n_frames = 5;
  TeachRecorder teach;
  ASSERT_TRUE(teach.Start(path_, options).ok());
  for (int i = 0; i < 21; ++i) ASSERT_TRUE(teach.Offer(Frame(i), {1.0 * i, 0, 1}).status.ok());
  ASSERT_TRUE(teach.Finish().ok());
  EXPECT_EQ(teach.keyframes(), 5);  // frames 0, 5, 10, 15, 20
}

TEST_F(Teach, AKeyframeAtEveryHeightStepOfAClimbOnTheSpot) {
  TeachOptions options;
  options.max_height_change_m = 0.5;
  TeachRecorder teach;
  ASSERT_TRUE(teach.Start(path_, options).ok());
  std::vector<int> height_keyframes;
  // One view throughout: up 2 m and down 1 m again, 0.125 m a frame.
  for (int i = 0; i <= 24; ++i) {
    const double altitude = i <= 16 ? 1.0 + 0.125 * i : 3.0 - 0.125 * (i - 16);
    const TeachStep step = teach.Offer(Frame(0), {0.1 * i, 90, altitude});
    ASSERT_TRUE(step.status.ok()) << step.status.ToString();
    if (!step.keyframe_added || i == 0) continue;
    EXPECT_STREQ(step.reason, "height") << "frame " << i << ": the view is the same";
    height_keyframes.push_back(i);
  }
  EXPECT_EQ(height_keyframes, (std::vector<int>{4, 8, 12, 16, 20, 24}));
  TeachOptions off;
  off.max_height_change_m = -1;
  EXPECT_NE(off.Check().message().find("max_height_change_m"), std::string::npos);
  off.max_height_change_m = std::nan("");
  EXPECT_FALSE(off.Check().ok());
}

TEST_F(Teach, RefusesBadFramesAndKeepsRecording) {
  TeachRecorder teach;
  ASSERT_TRUE(teach.Start(path_, TeachOptions{}).ok());
  ASSERT_TRUE(teach.Offer(Frame(0), {0, 10, 1}).status.ok());
  TeachStep step = teach.Offer(Frame(1), {0.1, std::nan(""), 1});
  EXPECT_NE(step.status.message().find("non-finite telemetry"), std::string::npos);
  cv::Mat small;
  cv::resize(Frame(1), small, {320, 240});
  step = teach.Offer(small, {0.1, 10, 1});
  EXPECT_NE(step.status.message().find("320x240"), std::string::npos);
  step = teach.Offer(cv::Mat(), {0.1, 10, 1});
  EXPECT_FALSE(step.status.ok());
  step = teach.Offer(Frame(2), {-5, 10, 1});
  EXPECT_NE(step.status.message().find("earlier"), std::string::npos);
  for (int i = 1; i < 30; ++i) ASSERT_TRUE(teach.Offer(Frame(i), {0.1 * i, 10, 1}).status.ok());
  ASSERT_TRUE(teach.Finish().ok());
  EXPECT_GE(teach.keyframes(), 2);
}

TEST_F(Teach, ARouteOfOneFrameIsNotARoute) {
  TeachRecorder teach;
  ASSERT_TRUE(teach.Start(path_, TeachOptions{}).ok());
  ASSERT_TRUE(teach.Offer(Frame(0), {0, 10, 1}).status.ok());
  const Status status = teach.Finish();
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(status.message().find("at least 2"), std::string::npos);
  TeachOptions off;
  off.min_match_fraction = 0;
  off.max_height_change_m = 0;
  EXPECT_NE(off.Check().message().find("trigger"), std::string::npos);
}

}  // namespace
}  // namespace retrace
