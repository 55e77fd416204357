#include "retrace/localization/keyframe_set.h"

#include <random>

#include <gtest/gtest.h>

#include "retrace/localization/keyframe_index.h"
#include "retrace/localization/segment_localizer.h"
#include "src/testing/synthetic_route.h"

namespace retrace {
namespace {

// The straight corridor route of segment_localizer_test, twice: every
// keyframe in memory, and the same keyframes read on demand from a
// "disk" (a vector) that counts its reads.
class OnDemandRoute : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = testing::MakeCorridorScene(3000, 12, 5, 4, 90, 1);
    for (int k = 0; k <= 10; ++k) {
      disk_.push_back(testing::RenderView(scene_, {0, 0, 2.0 * k, 0}, noise_, random_).features);
      ASSERT_TRUE(resident_.Add(disk_.back()).ok());
    }
    ASSERT_TRUE(on_demand_.Load(static_cast<int>(disk_.size()), 640, 480, Loader(), 4).ok());
  }
  KeyframeLoader Loader() {
    return [this](int k, FeatureSet* features) {
      ++reads_;
      if (k == unreadable_) return Status::CorruptData("checksum mismatch");
      *features = disk_[static_cast<std::size_t>(k)];
      return Status::Ok();
    };
  }
  FeatureSet Query(double z) { return testing::RenderView(scene_, {0, 0, z, 0}, noise_, random_).features; }

  testing::SyntheticScene scene_;
  testing::ViewNoise noise_;
  std::mt19937_64 random_{2};
  std::vector<FeatureSet> disk_;
  KeyframeSet resident_, on_demand_;
  int reads_ = 0;
  int unreadable_ = -1;
};

TEST_F(OnDemandRoute, LoadsNothingUntilAsked) {
  EXPECT_TRUE(on_demand_.on_demand());
  EXPECT_EQ(on_demand_.size(), 11);
  EXPECT_EQ(on_demand_.segment_count(), 10);
  EXPECT_EQ(on_demand_.resident(), 0);
  EXPECT_EQ(reads_, 0);
  EXPECT_EQ(on_demand_.features(7).size(), disk_[7].size());
  EXPECT_EQ(on_demand_.matcher(7).train_size(), static_cast<int>(disk_[7].size()));
  EXPECT_EQ(on_demand_.descriptors(7), disk_[7].descriptors);
  EXPECT_EQ(reads_, 1);  // the second and third look were in memory
  EXPECT_EQ(on_demand_.resident(), 1);
}

TEST_F(OnDemandRoute, KeepsAtMostTheCacheInMemoryAndWhatFetchHolds) {
  for (int k = 0; k < on_demand_.size(); ++k) {
    on_demand_.features(k);
    EXPECT_LE(on_demand_.resident(), 4);
  }
  const std::vector<int> window = {2, 3, 4, 5, 6, 7};  // more than the cache
  ASSERT_TRUE(on_demand_.Fetch(window).ok());
  EXPECT_EQ(on_demand_.resident(), 6);
  const int reads = reads_;
  for (int k : window) EXPECT_EQ(on_demand_.features(k).size(), disk_[static_cast<std::size_t>(k)].size());
  EXPECT_EQ(reads_, reads) << "a held keyframe was evicted";
  const std::vector<int> one = {9};
  ASSERT_TRUE(on_demand_.Fetch(one).ok());
  EXPECT_LE(on_demand_.resident(), 4);
}

TEST_F(OnDemandRoute, LocalizesExactlyAsTheResidentRoute) {
  KeyframeIndexOptions index_options;
  index_options.vocabulary_size = 256;
  index_options.training_descriptors = 4000;
  KeyframeIndex resident_index, on_demand_index;
  ASSERT_TRUE(resident_index.Build(resident_, index_options).ok());
  ASSERT_TRUE(on_demand_index.Build(on_demand_, index_options).ok());
  EXPECT_LE(on_demand_.resident(), 4);
  LocalizerOptions options;
  options.method = LocalizationMethod::kInlierCount;
  SegmentLocalizer a(&resident_, options), b(&on_demand_, options);
  a.SetIndex(&resident_index);
  b.SetIndex(&on_demand_index);
  for (double z : {1.0, 7.0, 15.0, 19.0}) {
    const FeatureSet query = Query(z);
    for (bool global : {true, false}) {
      const LocalizationResult ra = global ? a.LocalizeGlobal(query) : a.LocalizeWindow(query, 4, 1);
      const LocalizationResult rb = global ? b.LocalizeGlobal(query) : b.LocalizeWindow(query, 4, 1);
      ASSERT_TRUE(rb.status.ok()) << rb.status.ToString();
      EXPECT_EQ(ra.candidates, rb.candidates) << z;
      EXPECT_EQ(ra.scores, rb.scores) << z;
      EXPECT_EQ(ra.best_segment, rb.best_segment) << z;
    }
  }
  EXPECT_LE(on_demand_.resident(), 12);  // candidates and their neighbours
}

TEST_F(OnDemandRoute, AnUnreadableKeyframeFailsTheCallThatNeedsIt) {
  unreadable_ = 5;
  SegmentLocalizer localizer(&on_demand_, {});
  const LocalizationResult r = localizer.LocalizeWindow(Query(9), 4, 1);  // keyframes 3-6
  ASSERT_FALSE(r.status.ok());
  EXPECT_NE(r.status.message().find("keyframe 5"), std::string::npos) << r.status.message();
  EXPECT_NE(r.status.message().find("checksum mismatch"), std::string::npos) << r.status.message();
  EXPECT_TRUE(localizer.LocalizeWindow(Query(15), 7, 1).status.ok());  // keyframes 6-9 read fine
  KeyframeIndex index;
  EXPECT_FALSE(index.Build(on_demand_).ok());
  EXPECT_EQ(on_demand_.features(5).size(), 0u);  // never a half-read keyframe
}

TEST_F(OnDemandRoute, RefusesWhatCannotWork) {
  KeyframeSet set;
  EXPECT_FALSE(set.Load(3, 640, 480, Loader(), 3).ok());  // a window needs 4
  EXPECT_FALSE(set.Load(3, 640, 480, nullptr, 8).ok());
  EXPECT_FALSE(set.Load(3, 0, 480, Loader(), 8).ok());
  EXPECT_FALSE(on_demand_.Add(disk_[0]).ok());
  const std::vector<int> outside = {11};
  EXPECT_FALSE(on_demand_.Fetch(outside).ok());
  // A loader that returns features of another size is caught.
  ASSERT_TRUE(set.Load(2, 320, 240, Loader(), 4).ok());
  const std::vector<int> first = {0};
  const Status status = set.Fetch(first);
  EXPECT_NE(status.message().find("640x480"), std::string::npos) << status.message();
}

}  // namespace
}  // namespace retrace
