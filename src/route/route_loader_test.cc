#include "retrace/route/route_loader.h"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include <sqlite3.h>

#include "retrace/core/jpeg.h"
#include "retrace/heading/heading_cue.h"
#include "retrace/route/teach_recorder.h"
#include "src/route/index_codec.h"
#include "src/testing/synthetic_flight.h"
#include "src/testing/test_data.h"

namespace retrace {
namespace {

namespace fs = std::filesystem;

// A route of `count` keyframes without features, each with its telemetry, a
// flat thumbnail of grey level 40 + 10 k and that brightness.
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
    record.mean_intensity = 40 + 10 * k;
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
    options.build_index = false;  // these keyframes have no features to index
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

KeyframeIndexOptions SmallIndex() {
  KeyframeIndexOptions options;
  options.vocabulary_size = 512;
  options.training_descriptors = 5000;
  return options;
}

// A real route: a zoom flight into graf1.png, its index stored at Finish().
class TaughtRoute : public ::testing::Test {
 protected:
  void SetUp() override {
    const cv::Mat scene = testing::LoadOpenCvSample("graf1.png");
    if (scene.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
    path_ = (fs::temp_directory_path() / ("retrace_indexed_" + std::to_string(getpid()) + ".route")).string();
    fs::remove(path_);
    TeachOptions options;
    options.index = SmallIndex();
    TeachRecorder teach;
    ASSERT_TRUE(teach.Start(path_, options).ok());
    for (int i = 0; i < 30; ++i) {
      ASSERT_TRUE(teach.Offer(testing::FlightFrame(scene, i, {640, 480}), {0.05 * i, 90, 2}).status.ok());
    }
    ASSERT_TRUE(teach.Finish().ok());
    query_ = testing::FlightFrame(scene, 17, {640, 480});
  }
  void TearDown() override {
    if (!path_.empty()) fs::remove(path_);
  }
  void Sql(const std::string& sql) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
    char* error = nullptr;
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK) << (error ? error : "");
    sqlite3_free(error);
    sqlite3_close(db);
  }
  std::vector<double> Scores(const KeyframeIndex& index) {
    FeatureSet features;
    EXPECT_TRUE(FeatureExtractor().Extract(query_, &features).status.ok());
    std::vector<double> scores;
    EXPECT_TRUE(index.Score(features, &scores).ok());
    return scores;
  }
  RouteLoadOptions Load() const {
    RouteLoadOptions options;
    options.index = SmallIndex();
    return options;
  }
  std::string path_;
  cv::Mat query_;
};

TEST_F(TaughtRoute, TheIndexStoredAtTeachIsRestoredAndScoresAsOneBuiltNow) {
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.schema_version(), kRouteSchemaVersion);
  KeyframeIndexData stored;
  ASSERT_TRUE(reader.ReadIndex(&stored).ok());
  EXPECT_EQ(stored.options, SmallIndex());
  EXPECT_EQ(static_cast<int>(stored.keyframe_words.size()), reader.keyframes());
  LoadedRoute route;
  ASSERT_TRUE(LoadRoute(path_, &route, Load()).ok());
  EXPECT_TRUE(route.notes.empty()) << route.notes.front();
  ASSERT_TRUE(route.index.built());
  KeyframeIndex built;
  ASSERT_TRUE(built.Build(route.keyframes, SmallIndex()).ok());
  EXPECT_EQ(Scores(route.index), Scores(built)) << "a restored index scores exactly as a built one";
  for (const KeyframeMeta& m : route.meta) {
    EXPECT_GT(m.mean_intensity, 0) << "the brightness is stored at teach";
    EXPECT_GT(m.ground_intensity, 0) << "and the ground half's (schema 5)";
  }
  // Other options: built again, noted, and the stored one left alone.
  RouteLoadOptions other = Load();
  other.index.vocabulary_size = 256;
  other.cache_index = false;
  ASSERT_TRUE(LoadRoute(path_, &route, other).ok());
  ASSERT_EQ(route.notes.size(), 1u);
  EXPECT_NE(route.notes[0].find("other options"), std::string::npos) << route.notes[0];
  EXPECT_EQ(route.index.vocabulary_size(), 256);
}

TEST_F(TaughtRoute, ARouteOfSchema1IsUpgradedAtItsFirstLoad) {
  LoadedRoute before;
  ASSERT_TRUE(LoadRoute(path_, &before, Load()).ok());
  Sql("DROP TABLE keyframe_index; ALTER TABLE keyframes DROP COLUMN mean_intensity; "
      "ALTER TABLE keyframes DROP COLUMN fields_checksum; ALTER TABLE keyframes DROP COLUMN features_checksum; "
      "ALTER TABLE keyframes DROP COLUMN thumbnail_checksum; DELETE FROM meta WHERE key = 'checksum.header'; "
      "PRAGMA user_version = 1;");
  {
    RouteReader old;
    ASSERT_TRUE(old.Open(path_).ok());
    EXPECT_EQ(old.schema_version(), 1);
    KeyframeIndexData none;
    EXPECT_EQ(old.ReadIndex(&none).code(), StatusCode::kNotFound);
  }
  LoadedRoute first;
  ASSERT_TRUE(LoadRoute(path_, &first, Load()).ok());
  ASSERT_EQ(first.notes.size(), 3u);
  EXPECT_NE(first.notes[0].find("no checksums"), std::string::npos) << first.notes[0];
  EXPECT_NE(first.notes[1].find("stored it in the route"), std::string::npos) << first.notes[1];
  EXPECT_NE(first.notes[2].find("no heading cues"), std::string::npos) << first.notes[2];
  EXPECT_FALSE(first.heading_cues.available()) << "a schema-1 route has none, though the table is still there";
  for (std::size_t k = 0; k < first.meta.size(); ++k) {
    EXPECT_DOUBLE_EQ(first.meta[k].mean_intensity, before.meta[k].mean_intensity)
        << "keyframe " << k << ": the thumbnail's brightness, as stored at teach";
  }
  RouteReader upgraded;
  ASSERT_TRUE(upgraded.Open(path_).ok());
  EXPECT_EQ(upgraded.schema_version(), 2);
  LoadedRoute second;
  ASSERT_TRUE(LoadRoute(path_, &second, Load()).ok());
  ASSERT_EQ(second.notes.size(), 2u) << "the second start restores what the first stored";
  EXPECT_NE(second.notes[1].find("no heading cues"), std::string::npos) << second.notes[1];
  for (std::size_t k = 0; k < second.meta.size(); ++k) {
    EXPECT_DOUBLE_EQ(second.meta[k].mean_intensity, before.meta[k].mean_intensity);
    // Schema 2 stores no ground level: the first start must not have used
    // one either, or the same route would fly differently from then on.
    EXPECT_EQ(first.meta[k].ground_intensity, 0) << "keyframe " << k;
    EXPECT_EQ(second.meta[k].ground_intensity, 0) << "keyframe " << k;
  }
  EXPECT_EQ(Scores(second.index), Scores(before.index));
}

TEST_F(TaughtRoute, EveryKeyframeStoresItsHeadingCue) {
  LoadedRoute route;
  ASSERT_TRUE(LoadRoute(path_, &route, Load()).ok());
  ASSERT_TRUE(route.heading_cues.available());
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  int with_cue = 0;
  ASSERT_TRUE(reader.CountHeadingCues(&with_cue).ok());
  EXPECT_EQ(with_cue, route.size());
  const ImageShiftOptions options;
  for (int k = 0; k < route.size(); ++k) {
    const ImageCue* cue = nullptr;
    ASSERT_TRUE(route.heading_cues.Get(k, options, &cue).ok()) << "keyframe " << k;
    EXPECT_EQ(cue->image_width, 640);
    EXPECT_EQ(cue->image_height, 480);
  }
  // The first frame is the first keyframe: its stored cue finds it unmoved,
  // and its sky profile is stored exactly.
  const cv::Mat first = testing::FlightFrame(testing::LoadOpenCvSample("graf1.png"), 0, {640, 480});
  ImageCue frame;
  ASSERT_TRUE(MakeImageCue(first, options, &frame).ok());
  const ImageCue* stored = nullptr;
  ASSERT_TRUE(route.heading_cues.Get(0, options, &stored).ok());
  EXPECT_EQ(stored->sky, frame.sky);
  ShiftCurve curve;
  ASSERT_TRUE(CompareImageCues(*stored, frame, options, &curve).ok());
  EXPECT_NEAR(curve.Peak(), 0, 8.5);
  EXPECT_GT(curve.At(curve.Peak()), 0.9);

  ImageShiftOptions other = options;
  other.orientation_bins = 12;
  EXPECT_EQ(route.heading_cues.Get(1, other, &stored).code(), StatusCode::kFailedPrecondition);
  Sql("UPDATE keyframe_cues SET cue = substr(cue, 1, 100) WHERE idx = 2");
  LoadedRoute damaged;
  ASSERT_TRUE(LoadRoute(path_, &damaged, Load()).ok());
  const Status status = damaged.heading_cues.Get(2, options, &stored);
  EXPECT_EQ(status.code(), StatusCode::kCorruptData);
  EXPECT_NE(status.message().find("keyframe 2"), std::string::npos) << status.message();
  EXPECT_EQ(stored, nullptr);
  EXPECT_TRUE(damaged.heading_cues.Get(3, options, &stored).ok()) << "one damaged cue spoils no other";
}

TEST(LoadRoute, ARouteTaughtWithoutHeadingCuesSaysSo) {
  const cv::Mat scene = testing::LoadOpenCvSample("graf1.png");
  if (scene.empty()) GTEST_SKIP() << testing::MissingSampleMessage("graf1.png");
  const std::string path =
      (fs::temp_directory_path() / ("retrace_nocue_" + std::to_string(getpid()) + ".route")).string();
  fs::remove(path);
  TeachOptions options;
  options.index = SmallIndex();
  options.store_heading_cue = false;
  TeachRecorder teach;
  ASSERT_TRUE(teach.Start(path, options).ok());
  for (int i = 0; i < 6; ++i)
    ASSERT_TRUE(teach.Offer(testing::FlightFrame(scene, i, {320, 240}), {0.1 * i, 0, 2}).status.ok());
  ASSERT_TRUE(teach.Finish().ok());
  LoadedRoute route;
  RouteLoadOptions load;
  load.index = SmallIndex();
  ASSERT_TRUE(LoadRoute(path, &route, load).ok());
  EXPECT_FALSE(route.heading_cues.available());
  ASSERT_EQ(route.notes.size(), 1u);
  EXPECT_NE(route.notes[0].find("no heading cues"), std::string::npos) << route.notes[0];
  fs::remove(path);
}

TEST_F(TaughtRoute, ACorruptStoredIndexIsRefusedThenBuiltAgain) {
  Sql("UPDATE keyframe_index SET words = x'05000000010002'");
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  KeyframeIndexData stored;
  EXPECT_EQ(reader.ReadIndex(&stored).code(), StatusCode::kCorruptData);
  LoadedRoute route;
  RouteLoadOptions options = Load();
  options.cache_index = false;
  ASSERT_TRUE(LoadRoute(path_, &route, options).ok());
  ASSERT_FALSE(route.notes.empty());
  EXPECT_NE(route.notes[0].find("not used"), std::string::npos) << route.notes[0];
  EXPECT_TRUE(route.index.built());
  Sql("UPDATE keyframe_index SET options = '512 5000 8'");
  EXPECT_EQ(reader.ReadIndex(&stored).code(), StatusCode::kCorruptData);
}

TEST(IndexCodec, RefusesForgedWordLists) {
  std::vector<std::uint8_t> bytes;
  internal::EncodeKeyframeWords({{1, 2, 3}, {}, {7}}, &bytes);
  std::vector<std::vector<std::uint16_t>> words;
  ASSERT_TRUE(internal::DecodeKeyframeWords(bytes, 3, &words).ok());
  EXPECT_EQ(words, (std::vector<std::vector<std::uint16_t>>{{1, 2, 3}, {}, {7}}));
  EXPECT_EQ(internal::DecodeKeyframeWords(bytes, 2, &words).code(), StatusCode::kCorruptData) << "bytes left over";
  EXPECT_EQ(internal::DecodeKeyframeWords(bytes, 4, &words).code(), StatusCode::kCorruptData) << "too few lists";
  EXPECT_EQ(internal::DecodeKeyframeWords(bytes, 1 << 30, &words).code(), StatusCode::kCorruptData)
      << "a forged keyframe count allocates nothing";
  const std::vector<std::uint8_t> huge = {0xFF, 0xFF, 0xFF, 0x7F, 1, 0};
  EXPECT_EQ(internal::DecodeKeyframeWords(huge, 1, &words).code(), StatusCode::kCorruptData);
  std::vector<Descriptor> vocabulary;
  EXPECT_FALSE(internal::DecodeVocabulary(std::vector<std::uint8_t>(33), &vocabulary).ok());
  KeyframeIndexOptions options;
  EXPECT_TRUE(internal::DecodeIndexOptions(internal::EncodeIndexOptions(SmallIndex()), &options).ok());
  EXPECT_EQ(options, SmallIndex());
  EXPECT_FALSE(internal::DecodeIndexOptions("512 5000 8 1 extra", &options).ok());
  EXPECT_FALSE(internal::DecodeIndexOptions("1 5000 8 1", &options).ok()) << "a vocabulary of 1 word";
  KeyframeIndex index;
  EXPECT_EQ(index.Restore({SmallIndex(), std::vector<Descriptor>(4), {{1, 9}}}).code(), StatusCode::kCorruptData)
      << "a word id outside the vocabulary";
  EXPECT_EQ(index.Restore({SmallIndex(), std::vector<Descriptor>(4), {{2, 1}}}).code(), StatusCode::kCorruptData)
      << "unsorted words";
}

}  // namespace
}  // namespace retrace
