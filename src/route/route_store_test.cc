#include "retrace/route/route_store.h"

#include <signal.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "src/route/feature_codec.h"
#include "src/route/record_checksum.h"

namespace retrace {
namespace {

namespace fs = std::filesystem;

FeatureSet RandomFeatures(int n, std::uint64_t seed, bool angles = false) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<float> x(27, 612), y(27, 452), size(9, 200), response(200, 90000);
  FeatureSet f;
  f.image_width = 640;
  f.image_height = 480;
  for (int i = 0; i < n; ++i) {
    Keypoint k;
    k.x = x(random);
    k.y = y(random);
    k.size = size(random);
    k.response = response(random);
    k.octave = static_cast<int>(random() % 4);
    k.laplacian = random() % 2 ? 1 : -1;
    k.angle = angles ? static_cast<float>(random() % 36000) / 100.0f : -1.0f;
    Descriptor d;
    for (auto& byte : d) byte = static_cast<std::uint8_t>(random());
    f.keypoints.push_back(k);
    f.descriptors.push_back(d);
  }
  return f;
}

void Sql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK) << (error ? error : "") << ": " << sql;
  sqlite3_free(error);
  sqlite3_close(db);
}

// What a forger who knows the format does after changing a setting: the
// header's checksum made to match again, so the bounds are what is tested.
void ResignHeader(const std::string& path) {
  std::map<std::string, std::string> meta;
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* select = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT key, value FROM meta", -1, &select, nullptr), SQLITE_OK);
  while (sqlite3_step(select) == SQLITE_ROW) {
    meta[reinterpret_cast<const char*>(sqlite3_column_text(select, 0))] =
        reinterpret_cast<const char*>(sqlite3_column_text(select, 1));
  }
  sqlite3_finalize(select);
  sqlite3_close(db);
  Sql(path, "UPDATE meta SET value = '" + std::to_string(internal::ChecksumHeader(meta, "checksum.header")) +
                "' WHERE key = 'checksum.header'");
}

class RouteFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("retrace_route_test_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "route.db").string();
    info_.image_width = 640;
    info_.image_height = 480;
  }
  void TearDown() override { fs::remove_all(dir_); }
  KeyframeRecord Keyframe(int i) {
    KeyframeRecord k;
    k.timestamp = 0.5 * i;
    k.heading_deg = 10.0 * i;
    k.altitude_m = 1.5 + 0.1 * i;
    k.features = RandomFeatures(300, static_cast<std::uint64_t>(i) + 1);
    k.thumbnail_jpeg = {0xFF, 0xD8, static_cast<std::uint8_t>(i)};
    k.mean_intensity = 100 + i;
    k.ground_intensity = 60.5 + i;
    if (i % 2 == 0) k.heading_cue = {'R', 'H', 'C', '1', static_cast<std::uint8_t>(i)};  // odd ones have none
    return k;
  }
  fs::path dir_;
  std::string path_;
  RouteInfo info_;
};

void ExpectSameFeatures(const FeatureSet& a, const FeatureSet& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.image_width, b.image_width);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a.keypoints[i].x, b.keypoints[i].x, 1.0 / 32);
    EXPECT_NEAR(a.keypoints[i].y, b.keypoints[i].y, 1.0 / 32);
    EXPECT_NEAR(a.keypoints[i].size, b.keypoints[i].size, 1.0 / 32);
    EXPECT_NEAR(a.keypoints[i].response / b.keypoints[i].response, 1.0, 0.05);
    EXPECT_EQ(a.keypoints[i].octave, b.keypoints[i].octave);
    EXPECT_EQ(a.keypoints[i].laplacian, b.keypoints[i].laplacian);
    if (a.keypoints[i].angle < 0) {
      EXPECT_LT(b.keypoints[i].angle, 0);
    } else {
      EXPECT_NEAR(a.keypoints[i].angle, b.keypoints[i].angle, 0.006);
    }
    ASSERT_EQ(a.descriptors[i], b.descriptors[i]);
  }
}

TEST_F(RouteFile, RoundTripsKeyframesAndSettings) {
  info_.metadata = {{"pilot", "ana"}, {"place", "quarry"}};
  info_.extractor.detector.hessian_threshold = 350;
  auto pattern = std::make_shared<BriefPattern>(DefaultBriefPattern());
  (*pattern)[0] = {1, 2, -3, -4};
  info_.extractor.descriptor.pattern = pattern;
  {
    RouteWriter writer;
    ASSERT_TRUE(writer.Create(path_, info_).ok());
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(writer.Append(Keyframe(i)).ok());
    EXPECT_EQ(writer.keyframes(), 4);
    ASSERT_TRUE(writer.Close().ok());
  }
  EXPECT_FALSE(fs::exists(path_ + "-wal")) << "Close() folds the WAL into the file";
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.keyframes(), 4);
  int cues = 0;
  ASSERT_TRUE(reader.CountHeadingCues(&cues).ok());
  EXPECT_EQ(cues, 2);
  EXPECT_EQ(reader.info().image_width, 640);
  EXPECT_EQ(reader.info().metadata.at("pilot"), "ana");
  EXPECT_DOUBLE_EQ(reader.info().extractor.detector.hessian_threshold, 350);
  ASSERT_TRUE(reader.info().extractor.descriptor.pattern);
  EXPECT_EQ((*reader.info().extractor.descriptor.pattern)[0].x2, -3);
  EXPECT_FALSE(reader.info().created.empty());
  for (int i = 0; i < 4; ++i) {
    KeyframeRecord k;
    ASSERT_TRUE(reader.Read(i, &k).ok());
    const KeyframeRecord expected = Keyframe(i);
    EXPECT_DOUBLE_EQ(k.heading_deg, expected.heading_deg);
    EXPECT_DOUBLE_EQ(k.altitude_m, expected.altitude_m);
    EXPECT_DOUBLE_EQ(k.mean_intensity, expected.mean_intensity);
    EXPECT_DOUBLE_EQ(k.ground_intensity, expected.ground_intensity);
    EXPECT_EQ(k.thumbnail_jpeg, expected.thumbnail_jpeg);
    EXPECT_EQ(k.heading_cue, expected.heading_cue) << "keyframe " << i;
    std::vector<std::uint8_t> cue;
    EXPECT_EQ(reader.ReadHeadingCue(i, &cue).code(), i % 2 == 0 ? StatusCode::kOk : StatusCode::kNotFound);
    EXPECT_EQ(cue, expected.heading_cue);
    ExpectSameFeatures(expected.features, k.features);
    FeatureSet alone;
    ASSERT_TRUE(reader.ReadFeatures(i, &alone).ok());
    ExpectSameFeatures(expected.features, alone);
  }
  KeyframeRecord k;
  EXPECT_NE(reader.Read(4, &k).message().find("not in the route"), std::string::npos);
  FeatureSet f;
  EXPECT_NE(reader.ReadFeatures(-1, &f).message().find("not in the route"), std::string::npos);
}

TEST_F(RouteFile, OneThousandFeaturesFitIn40Kilobytes) {
  {
    RouteWriter writer;
    ASSERT_TRUE(writer.Create(path_, info_).ok());
    for (int i = 0; i < 20; ++i) {
      KeyframeRecord k = Keyframe(i);
      k.features = RandomFeatures(1000, static_cast<std::uint64_t>(i) + 7);
      k.thumbnail_jpeg.clear();
      ASSERT_TRUE(writer.Append(k).ok());
    }
    ASSERT_TRUE(writer.Close().ok());
  }
  const double per_keyframe = static_cast<double>(fs::file_size(path_)) / 20;
  EXPECT_LE(per_keyframe, 40.0 * 1024) << per_keyframe << " bytes per keyframe";
}

TEST_F(RouteFile, NeverOverwritesARecordedRoute) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  ASSERT_TRUE(writer.Append(Keyframe(0)).ok());
  ASSERT_TRUE(writer.Close().ok());
  RouteWriter again;
  const Status status = again.Create(path_, info_);
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(status.message().find("will not overwrite"), std::string::npos);
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.keyframes(), 1);
  EXPECT_TRUE(again.Create(path_, info_, /*overwrite=*/true).ok());
}

TEST_F(RouteFile, RefusesBadKeyframesAndKeepsTheRest) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  ASSERT_TRUE(writer.Append(Keyframe(0)).ok());
  KeyframeRecord nan = Keyframe(1);
  nan.altitude_m = std::nan("");
  EXPECT_NE(writer.Append(nan).message().find("altitude is not a finite number"), std::string::npos);
  KeyframeRecord small = Keyframe(1);
  small.features.image_width = 320;
  EXPECT_NE(writer.Append(small).message().find("320x480"), std::string::npos);
  KeyframeRecord back = Keyframe(1);
  back.timestamp = -1;
  EXPECT_NE(writer.Append(back).message().find("back in time"), std::string::npos);
  KeyframeRecord glare = Keyframe(1);
  glare.ground_intensity = 256;
  EXPECT_NE(writer.Append(glare).message().find("ground_intensity must be a grey level"), std::string::npos);
  ASSERT_TRUE(writer.Append(Keyframe(1)).ok());
  ASSERT_TRUE(writer.Close().ok());
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.keyframes(), 2);
}

TEST_F(RouteFile, OpeningSaysWhatIsWrong) {
  RouteReader reader;
  EXPECT_EQ(reader.Open((dir_ / "missing.db").string()).code(), StatusCode::kNotFound);
  EXPECT_NE(reader.Open(dir_.string()).message().find("folder"), std::string::npos);
  const std::string text = (dir_ / "notes.txt").string();
  std::ofstream(text) << "this is not a route, just some notes that are long enough to look like a file\n";
  Status status = reader.Open(text);
  EXPECT_EQ(status.code(), StatusCode::kCorruptData) << status.ToString();
  EXPECT_NE(status.message().find("not"), std::string::npos);

  const std::string foreign = (dir_ / "other.sqlite").string();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(foreign.c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "CREATE TABLE t(x); INSERT INTO t VALUES (1);", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  status = reader.Open(foreign);
  EXPECT_NE(status.message().find("another application"), std::string::npos) << status.ToString();

  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  ASSERT_TRUE(writer.Append(Keyframe(0)).ok());
  ASSERT_TRUE(writer.Close().ok());
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "PRAGMA user_version = 7;", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  status = reader.Open(path_);
  EXPECT_NE(status.message().find("newer retrace"), std::string::npos) << status.ToString();
}

TEST_F(RouteFile, ForgedSettingsAreRefusedNotCast) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  ASSERT_TRUE(writer.Append(Keyframe(0)).ok());
  ASSERT_TRUE(writer.Close().ok());
  struct Forgery {
    const char* sql;
    const char* message;
  };
  for (const Forgery& f :
       {Forgery{"UPDATE meta SET value = '65535' WHERE key = 'image_width'; "
                "UPDATE meta SET value = '24576' WHERE key = 'image_height';",
                "camera size 65535x24576"},
        Forgery{"UPDATE meta SET value = '1e10' WHERE key = 'detector.octaves';", "detector.octaves"},
        Forgery{"UPDATE meta SET value = '2.5' WHERE key = 'descriptor.bytes';", "descriptor.bytes"}}) {
    const std::string copy = (dir_ / "forged.db").string();
    fs::copy_file(path_, copy, fs::copy_options::overwrite_existing);
    Sql(copy, f.sql);
    RouteReader reader;
    Status status = reader.Open(copy);
    EXPECT_EQ(status.code(), StatusCode::kCorruptData) << f.sql;
    EXPECT_NE(status.message().find("route header: checksum mismatch"), std::string::npos) << status.ToString();
    ResignHeader(copy);
    status = reader.Open(copy);
    EXPECT_EQ(status.code(), StatusCode::kCorruptData) << f.sql;
    EXPECT_NE(status.message().find(f.message), std::string::npos) << status.ToString();
  }
}

TEST_F(RouteFile, OverwriteReplacesOnlyARoute) {
  RouteWriter writer;
  EXPECT_EQ(writer.Create("", info_).code(), StatusCode::kInvalidArgument);
  const fs::path folder = dir_ / "a-folder";
  fs::create_directories(folder);
  EXPECT_EQ(writer.Create(folder.string(), info_, /*overwrite=*/true).code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(fs::is_directory(folder)) << "a folder in the way stays";
  const std::string notes = (dir_ / "notes.db").string();
  std::ofstream(notes) << "a file of someone else's, named like a route";
  const Status refused = writer.Create(notes, info_, /*overwrite=*/true);
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.message().find("not a retrace route"), std::string::npos) << refused.ToString();
  EXPECT_TRUE(fs::exists(notes));
  const std::string empty = (dir_ / "empty.db").string();
  std::ofstream{empty};
  EXPECT_TRUE(writer.Create(empty, info_, /*overwrite=*/true).ok()) << "an empty file holds nothing to lose";
  ASSERT_TRUE(writer.Close().ok());
  RouteInfo huge = info_;
  huge.image_width = 65535;
  huge.image_height = 24576;
  EXPECT_EQ(writer.Create((dir_ / "huge.db").string(), huge).code(), StatusCode::kInvalidArgument);
}

TEST_F(RouteFile, OneWriterPerRouteAndTheHolderIsNamed) {
  RouteWriter first;
  ASSERT_TRUE(first.Reserve(path_).ok());
  RouteWriter second;
  Status refused = second.Reserve(path_, /*overwrite=*/true);
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.message().find("being written by process " + std::to_string(getpid())), std::string::npos)
      << refused.ToString();
  EXPECT_EQ(second.Create(path_, info_, /*overwrite=*/true).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(first.Create(path_, info_).ok());
  ASSERT_TRUE(first.Append(Keyframe(0)).ok());
  ASSERT_TRUE(first.Close().ok());
  // Released: the next writer may replace it, and the old route stays
  // whole until that writer's Create.
  ASSERT_TRUE(second.Reserve(path_, /*overwrite=*/true).ok());
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.keyframes(), 1) << "reserving replaces nothing yet";
  ASSERT_TRUE(second.Create(path_, info_, /*overwrite=*/true).ok());
  ASSERT_TRUE(second.Close().ok());
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.keyframes(), 0);
}

TEST_F(RouteFile, AWriterReservedForASecondRouteStartsItAfresh) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  ASSERT_TRUE(writer.Append(Keyframe(0)).ok());
  ASSERT_TRUE(writer.Append(Keyframe(1)).ok());
  ASSERT_TRUE(writer.Close().ok());
  const std::string second = (dir_ / "second.db").string();
  ASSERT_TRUE(writer.Reserve(second).ok());
  ASSERT_TRUE(writer.Create(second, info_).ok());
  EXPECT_EQ(writer.keyframes(), 0);
  ASSERT_TRUE(writer.Append(Keyframe(0)).ok()) << "the first route's last timestamp does not carry over";
  ASSERT_TRUE(writer.Close().ok());
  RouteReader reader;
  ASSERT_TRUE(reader.Open(second).ok());
  ASSERT_EQ(reader.keyframes(), 1);
  KeyframeRecord k;
  EXPECT_TRUE(reader.Read(0, &k).ok());
}

TEST_F(RouteFile, AReservationNeverCreatedLeavesNoFile) {
  {
    RouteWriter writer;
    ASSERT_TRUE(writer.Reserve(path_).ok());
    EXPECT_TRUE(fs::exists(path_));
  }
  EXPECT_FALSE(fs::exists(path_)) << "a teach stopped before its first keyframe leaves nothing behind";
}

TEST_F(RouteFile, AWriterKilledMidTeachReleasesItsLock) {
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    RouteWriter writer;
    const char ok = writer.Reserve(path_).ok() ? 1 : 0;
    (void)!write(ready[1], &ok, 1);
    pause();  // until killed
    _exit(0);
  }
  char ok = 0;
  ASSERT_EQ(read(ready[0], &ok, 1), 1);
  ASSERT_EQ(ok, 1);
  RouteWriter writer;
  const Status refused = writer.Reserve(path_, /*overwrite=*/true);
  EXPECT_NE(refused.message().find("process " + std::to_string(child)), std::string::npos) << refused.ToString();
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  EXPECT_TRUE(writer.Reserve(path_, /*overwrite=*/true).ok()) << "the kernel drops a dead writer's lock";
  close(ready[0]);
  close(ready[1]);
}

TEST_F(RouteFile, ACorruptKeyframeIsReportedNotTrusted) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  ASSERT_TRUE(writer.Append(Keyframe(0)).ok());
  ASSERT_TRUE(writer.Append(Keyframe(1)).ok());
  ASSERT_TRUE(writer.Close().ok());
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path_.c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "UPDATE keyframes SET features = substr(features, 1, 100) WHERE idx = 1;", nullptr, nullptr,
               nullptr);
  sqlite3_close(db);
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  KeyframeRecord k;
  EXPECT_TRUE(reader.Read(0, &k).ok());
  const Status status = reader.Read(1, &k);
  EXPECT_EQ(status.code(), StatusCode::kCorruptData);
  EXPECT_NE(status.message().find("keyframe 1"), std::string::npos);
  FeatureSet features;
  EXPECT_EQ(reader.ReadFeatures(1, &features).code(), StatusCode::kCorruptData);
  EXPECT_TRUE(features.keypoints.empty());
}

// Each part of a keyframe changed as damage would change it (a value, a
// byte in a blob, a record moved to another row): found by the read of that
// part, named, and listed by Verify; the untouched keyframes still read.
TEST_F(RouteFile, EveryDamagedPartIsFoundAndNamed) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(writer.Append(Keyframe(i)).ok());
  ASSERT_TRUE(writer.Close().ok());
  struct Damage {
    const char* sql;
    const char* message;
  };
  for (const Damage& d : {
           Damage{"UPDATE keyframes SET heading_deg = heading_deg + 0.001 WHERE idx = 1", "keyframe 1's telemetry"},
           Damage{"UPDATE keyframes SET mean_intensity = 12 WHERE idx = 1", "keyframe 1's telemetry"},
           Damage{"UPDATE keyframes SET ground_intensity = 12 WHERE idx = 1", "keyframe 1's telemetry"},
           Damage{"UPDATE keyframes SET ground_intensity = -3 WHERE idx = 1",
                  "keyframe 1's ground_intensity is not a grey level"},
           Damage{"UPDATE keyframes SET timestamp = 'soon' WHERE idx = 1", "keyframe 1's timestamp is not a number"},
           Damage{"UPDATE keyframes SET features = substr(features, 1, 50) || x'AB' || substr(features, 52) "
                  "WHERE idx = 1",
                  "keyframe 1's features"},
           Damage{"UPDATE keyframes SET features = (SELECT features FROM keyframes WHERE idx = 0) WHERE idx = 1",
                  "keyframe 1's features"},
           Damage{"UPDATE keyframes SET thumbnail = x'FFD8AA' WHERE idx = 1", "keyframe 1's thumbnail"},
           Damage{"UPDATE keyframe_cues SET idx = 1 WHERE idx = 0", "keyframe 1's heading cue"},
       }) {
    const std::string copy = (dir_ / "damaged.db").string();
    fs::copy_file(path_, copy, fs::copy_options::overwrite_existing);
    Sql(copy, d.sql);
    RouteReader reader;
    ASSERT_TRUE(reader.Open(copy).ok()) << d.sql;
    KeyframeRecord k;
    EXPECT_TRUE(reader.Read(2, &k).ok()) << d.sql;
    const Status status = reader.Read(1, &k);
    EXPECT_EQ(status.code(), StatusCode::kCorruptData) << d.sql;
    EXPECT_NE(status.message().find(d.message), std::string::npos) << status.ToString();
    EXPECT_TRUE(k.features.keypoints.empty()) << "never half a keyframe";
    RouteVerification report;
    ASSERT_TRUE(reader.Verify(&report).ok());
    ASSERT_EQ(report.problems.size(), 1u) << d.sql;
    EXPECT_NE(report.problems[0].find(d.message), std::string::npos) << report.problems[0];
  }
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_TRUE(reader.checksummed());
  RouteVerification report;
  ASSERT_TRUE(reader.Verify(&report).ok());
  EXPECT_TRUE(report.whole()) << report.problems.front();
  EXPECT_EQ(report.keyframes, 3);
  EXPECT_EQ(report.heading_cues, 2);
}

// The hostile-input finding: of 120 routes with one flipped byte, 49 read
// without a word. Each flip must now be refused or change nothing read.
TEST_F(RouteFile, AFlippedByteAnywhereIsRefusedOrHarmless) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(writer.Append(Keyframe(i)).ok());
  ASSERT_TRUE(writer.Close().ok());
  std::vector<KeyframeRecord> original(4);
  {
    RouteReader reader;
    ASSERT_TRUE(reader.Open(path_).ok());
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(reader.Read(i, &original[i]).ok());
  }
  std::vector<char> bytes(fs::file_size(path_));
  std::ifstream(path_, std::ios::binary).read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  constexpr int kFlips = 120;
  int refused = 0;
  for (int flip = 0; flip < kFlips; ++flip) {
    // Past the 100-byte SQLite header, whose damage SQLite reports itself.
    const std::size_t at = 100 + (bytes.size() - 100) * static_cast<std::size_t>(flip) / kFlips + flip % 7;
    std::vector<char> damaged = bytes;
    damaged[at] = static_cast<char>(damaged[at] ^ (1 << (flip % 8)));
    const std::string copy = (dir_ / "flipped.db").string();
    std::ofstream(copy, std::ios::binary | std::ios::trunc)
        .write(damaged.data(), static_cast<std::streamsize>(damaged.size()));
    RouteReader reader;
    if (!reader.Open(copy).ok()) {
      ++refused;
      continue;
    }
    RouteVerification report;
    if (!reader.Verify(&report).ok() || !report.whole()) {
      ++refused;
      continue;
    }
    ASSERT_EQ(reader.keyframes(), 4) << "flip at " << at;
    for (int i = 0; i < 4; ++i) {
      KeyframeRecord k;
      ASSERT_TRUE(reader.Read(i, &k).ok()) << "flip at " << at;
      EXPECT_EQ(k.timestamp, original[i].timestamp) << "flip at " << at << " changed keyframe " << i;
      EXPECT_EQ(k.heading_deg, original[i].heading_deg) << "flip at " << at;
      EXPECT_EQ(k.altitude_m, original[i].altitude_m) << "flip at " << at;
      EXPECT_EQ(k.thumbnail_jpeg, original[i].thumbnail_jpeg) << "flip at " << at;
      EXPECT_EQ(k.heading_cue, original[i].heading_cue) << "flip at " << at;
      ASSERT_EQ(k.features.size(), original[i].features.size()) << "flip at " << at;
      EXPECT_EQ(k.features.descriptors, original[i].features.descriptors) << "flip at " << at;
    }
  }
  // Most of the file is the keyframes' blobs: most flips must be caught.
  EXPECT_GT(refused, kFlips / 2);
}

TEST_F(RouteFile, ARouteWithoutChecksumsStillOpens) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(writer.Append(Keyframe(i)).ok());
  ASSERT_TRUE(writer.Close().ok());
  // What a schema-3 file holds: no checksum columns, no header checksum.
  Sql(path_,
      "ALTER TABLE keyframes DROP COLUMN fields_checksum; ALTER TABLE keyframes DROP COLUMN features_checksum; "
      "ALTER TABLE keyframes DROP COLUMN thumbnail_checksum; ALTER TABLE keyframe_cues DROP COLUMN checksum; "
      "ALTER TABLE keyframe_index DROP COLUMN checksum; DELETE FROM meta WHERE key = 'checksum.header'; "
      "PRAGMA user_version = 3;");
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_FALSE(reader.checksummed());
  KeyframeRecord k;
  ASSERT_TRUE(reader.Read(0, &k).ok());
  EXPECT_EQ(k.heading_cue, Keyframe(0).heading_cue);
  RouteVerification report;
  ASSERT_TRUE(reader.Verify(&report).ok());
  EXPECT_TRUE(report.whole());
  EXPECT_FALSE(report.checksummed);
  // Text in a REAL column is refused, checksum or not.
  Sql(path_, "UPDATE keyframes SET altitude_m = 'high' WHERE idx = 1");
  ASSERT_TRUE(reader.Open(path_).ok());
  std::vector<KeyframeMeta> meta;
  const Status status = reader.ReadAllMeta(&meta);
  EXPECT_NE(status.message().find("keyframe 1's altitude is not a number"), std::string::npos) << status.ToString();
}

// A schema-4 file: no ground_intensity column, and telemetry checksums
// made without it. It opens, checks, and reads its ground level as unknown.
TEST_F(RouteFile, ARouteOfSchema4ReadsItsGroundLevelAsUnknown) {
  RouteWriter writer;
  ASSERT_TRUE(writer.Create(path_, info_).ok());
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(writer.Append(Keyframe(i)).ok());
  ASSERT_TRUE(writer.Close().ok());
  std::string sql = "ALTER TABLE keyframes DROP COLUMN ground_intensity; PRAGMA user_version = 4;";
  for (int i = 0; i < 2; ++i) {
    const KeyframeRecord k = Keyframe(i);
    sql += "UPDATE keyframes SET fields_checksum = " +
           std::to_string(internal::ChecksumKeyframeFields(i, k.timestamp, k.heading_deg, k.altitude_m,
                                                           k.mean_intensity, std::nullopt)) +
           " WHERE idx = " + std::to_string(i) + ";";
  }
  Sql(path_, sql);
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.schema_version(), 4);
  std::vector<KeyframeMeta> meta;
  ASSERT_TRUE(reader.ReadAllMeta(&meta).ok());
  ASSERT_EQ(meta.size(), 2u);
  EXPECT_DOUBLE_EQ(meta[1].mean_intensity, 101);
  EXPECT_EQ(meta[1].ground_intensity, 0) << "unknown: repeat then matches the whole frame's brightness";
  RouteVerification report;
  ASSERT_TRUE(reader.Verify(&report).ok());
  EXPECT_TRUE(report.whole());
  EXPECT_TRUE(report.checksummed);
}

TEST_F(RouteFile, AProcessKilledMidTeachKeepsEveryCommittedKeyframe) {
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(pipe_fds[0]);
    RouteWriter writer;
    if (!writer.Create(path_, info_).ok()) _exit(2);
    for (int i = 0;; ++i) {
      if (!writer.Append(Keyframe(i)).ok()) _exit(3);
      const char committed = 1;
      if (write(pipe_fds[1], &committed, 1) != 1) _exit(4);
    }
  }
  close(pipe_fds[1]);
  int committed = 0;
  char byte;
  while (committed < 6 && read(pipe_fds[0], &byte, 1) == 1) ++committed;
  kill(child, SIGKILL);  // mid-write of the next keyframe, most likely
  int wstatus = 0;
  waitpid(child, &wstatus, 0);
  close(pipe_fds[0]);
  ASSERT_EQ(committed, 6) << "the child failed before committing 6 keyframes";
  ASSERT_TRUE(WIFSIGNALED(wstatus));
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_GE(reader.keyframes(), 6);
  for (int i = 0; i < reader.keyframes(); ++i) {
    KeyframeRecord k;
    ASSERT_TRUE(reader.Read(i, &k).ok()) << "keyframe " << i;
    EXPECT_DOUBLE_EQ(k.heading_deg, 10.0 * i);
  }
}

TEST_F(RouteFile, AFullDiskStopsTeachWithoutLosingKeyframes) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The file-size limit stands in for a full disk: writes past it fail.
    signal(SIGXFSZ, SIG_IGN);
    rlimit limit{120 * 1024, 120 * 1024};
    setrlimit(RLIMIT_FSIZE, &limit);
    RouteWriter writer;
    if (!writer.Create(path_, info_).ok()) _exit(100);
    int committed = 0;
    for (int i = 0; i < 50; ++i) {
      const Status status = writer.Append(Keyframe(i));
      if (!status.ok()) {
        const bool says_so = status.message().find(path_) != std::string::npos;
        _exit(says_so ? committed : 101);
      }
      ++committed;
    }
    _exit(102);
  }
  int wstatus = 0;
  waitpid(child, &wstatus, 0);
  ASSERT_TRUE(WIFEXITED(wstatus));
  const int committed = WEXITSTATUS(wstatus);
  ASSERT_GT(committed, 0);
  ASSERT_LT(committed, 50) << "exit code " << committed;
  RouteReader reader;
  ASSERT_TRUE(reader.Open(path_).ok());
  EXPECT_EQ(reader.keyframes(), committed);
  for (int i = 0; i < reader.keyframes(); ++i) {
    KeyframeRecord k;
    EXPECT_TRUE(reader.Read(i, &k).ok()) << "keyframe " << i;
  }
}

TEST(RouteCompatibility, NamesEveryDifference) {
  RouteInfo route;
  route.image_width = 640;
  route.image_height = 480;
  FeatureExtractorOptions same;
  EXPECT_TRUE(CheckRouteCompatible(route, same, 640, 480).ok());
  FeatureExtractorOptions threshold = same;
  threshold.detector.hessian_threshold = 900;  // fewer features, same meaning
  EXPECT_TRUE(CheckRouteCompatible(route, threshold, 640, 480).ok());
  FeatureExtractorOptions other = same;
  other.descriptor.kernel_size = 5;
  other.detector.octaves = 3;
  const Status status = CheckRouteCompatible(route, other, 640, 360);
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition);
  for (const char* what : {"resolution (taught 640x480, now 640x360)", "octaves", "smoothing kernel"}) {
    EXPECT_NE(status.message().find(what), std::string::npos) << what << " in " << status.message();
  }
}

TEST(FeatureCodec, RoundTripsAndRejectsEveryTruncation) {
  for (bool angles : {false, true}) {
    const FeatureSet f = RandomFeatures(50, 3, angles);
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(internal::EncodeFeatures(f, &bytes).ok());
    EXPECT_EQ(bytes.size(), 16u + 50u * (angles ? 42u : 40u));
    FeatureSet back;
    ASSERT_TRUE(internal::DecodeFeatures(bytes, &back).ok());
    ExpectSameFeatures(f, back);
    for (std::size_t n = 0; n < bytes.size(); n += 7) {
      const Status status = internal::DecodeFeatures(std::span(bytes.data(), n), &back);
      ASSERT_EQ(status.code(), StatusCode::kCorruptData) << n;
      EXPECT_TRUE(back.empty());
    }
  }
  FeatureSet bad = RandomFeatures(2, 4);
  bad.keypoints[1].x = -3;
  std::vector<std::uint8_t> bytes;
  EXPECT_NE(internal::EncodeFeatures(bad, &bytes).message().find("keypoint 1"), std::string::npos);
  bad.keypoints[1].x = std::nanf("");
  EXPECT_FALSE(internal::EncodeFeatures(bad, &bytes).ok());
}

}  // namespace
}  // namespace retrace
