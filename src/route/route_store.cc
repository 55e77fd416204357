#include "retrace/route/route_store.h"

#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "retrace/core/image.h"
#include "src/route/feature_codec.h"
#include "src/route/index_codec.h"
#include "src/route/record_checksum.h"
#include "src/route/route_lock.h"
#include "src/route/route_schema.h"
#include "src/route/sqlite.h"

namespace retrace {
namespace {

using internal::kChecksumSchema;
using internal::kHeaderChecksumKey;
using internal::kRouteApplicationId;
using internal::RoutePart;
using internal::SqliteDatabase;
using internal::SqliteStatement;

// mean_intensity stands before the blobs: a column after a 40 KB blob lies
// in its overflow pages, so reading every keyframe's metadata would read the
// whole file (400 MB at 10 000 keyframes). An upgraded schema-1 file has it
// last (ALTER TABLE appends), which only makes its start slower. The
// checksums (schema 4, record_checksum.h) stand there too: one per part, so
// that each read checks just what it reads.
constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL) WITHOUT ROWID;
CREATE TABLE keyframes(
  idx INTEGER PRIMARY KEY,
  timestamp REAL NOT NULL,
  heading_deg REAL NOT NULL,
  altitude_m REAL NOT NULL,
  mean_intensity REAL,
  ground_intensity REAL,
  fields_checksum INTEGER NOT NULL,
  features_checksum INTEGER NOT NULL,
  thumbnail_checksum INTEGER NOT NULL,
  features BLOB NOT NULL,
  thumbnail BLOB);
CREATE TABLE keyframe_cues(idx INTEGER PRIMARY KEY, checksum INTEGER NOT NULL, cue BLOB NOT NULL);
)sql";

// Part of kSchema, and of what schema 2 added to a schema-1 file (whose
// index rows then carry no checksum: the file has none to trust).
constexpr const char* kIndexTable = R"sql(
CREATE TABLE keyframe_index(
  id INTEGER PRIMARY KEY CHECK (id = 0),
  keyframes INTEGER NOT NULL,
  checksum INTEGER,
  options TEXT NOT NULL,
  vocabulary BLOB NOT NULL,
  words BLOB NOT NULL);
)sql";

// What schema 2 added to a schema-1 file (CacheRouteIndex), kIndexTable besides.
constexpr const char* kUpgradeFrom1 = "ALTER TABLE keyframes ADD COLUMN mean_intensity REAL;";

// One row, replaced whole: the index always matches the keyframes it names.
// A file older than schema 4 has no checksum column to fill (schema 2, 3)
// or one its other records do not match (an upgraded schema 1): NULL.
Status WriteIndexRow(const SqliteDatabase& db, const KeyframeIndexData& index, int schema_version) {
  std::vector<std::uint8_t> vocabulary, words;
  internal::EncodeVocabulary(index.vocabulary, &vocabulary);
  internal::EncodeKeyframeWords(index.keyframe_words, &words);
  const auto keyframes = static_cast<std::int64_t>(index.keyframe_words.size());
  const std::string options = internal::EncodeIndexOptions(index.options);
  const bool checksummed = schema_version >= kChecksumSchema;
  SqliteStatement insert;
  Status status =
      insert.Prepare(db, checksummed ? "INSERT OR REPLACE INTO keyframe_index(id, keyframes, options, vocabulary, "
                                       "words, checksum) VALUES (0, ?, ?, ?, ?, ?)"
                                     : "INSERT OR REPLACE INTO keyframe_index(id, keyframes, options, vocabulary, "
                                       "words) VALUES (0, ?, ?, ?, ?)");
  if (!status.ok()) return status;
  insert.Bind(1, keyframes);
  insert.Bind(2, options);
  insert.Bind(3, std::span<const std::uint8_t>(vocabulary));
  insert.Bind(4, std::span<const std::uint8_t>(words));
  if (checksummed) insert.Bind(5, internal::ChecksumIndex(keyframes, options, vocabulary, words));
  if (insert.Step() != SQLITE_DONE) return db.Error("cannot store the keyframe index");
  return Status::Ok();
}
// Overwriting removes only what is a route (or an empty file, which holds
// nothing): never a folder, nor a file of another application.
Status CheckReplaceable(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    return Status::FailedPrecondition(path + " is not a file (a folder?); --overwrite replaces only a route");
  }
  if (std::filesystem::file_size(path, error) == 0 && !error) return Status::Ok();
  // The SQLite header (sqlite.org/fileformat.html): its 16-byte magic, and
  // the application id, big-endian, at offset 68.
  std::ifstream in(path, std::ios::binary);
  std::array<char, 72> head{};
  in.read(head.data(), head.size());
  std::int64_t id = 0;
  for (int i = 68; i < 72; ++i) id = (id << 8) | static_cast<unsigned char>(head[i]);
  if (!in || std::memcmp(head.data(), "SQLite format 3", 16) != 0 || id != kRouteApplicationId) {
    return Status::FailedPrecondition(path + " is not a retrace route; --overwrite replaces only a route");
  }
  return Status::Ok();
}

std::string NowIso8601() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buffer;
}
}  // namespace

Status CheckRouteCompatible(const RouteInfo& route, const FeatureExtractorOptions& options, int image_width,
                            int image_height) {
  std::vector<std::string> differences;
  auto differ = [&](const std::string& what, const std::string& taught, const std::string& now) {
    differences.push_back(what + " (taught " + taught + ", now " + now + ")");
  };
  if (route.image_width != image_width || route.image_height != image_height) {
    differ("camera resolution", std::to_string(route.image_width) + "x" + std::to_string(route.image_height),
           std::to_string(image_width) + "x" + std::to_string(image_height));
  }
  const FastHessianOptions& a = route.extractor.detector;
  const FastHessianOptions& b = options.detector;
  if (a.octaves != b.octaves) differ("detector octaves", std::to_string(a.octaves), std::to_string(b.octaves));
  if (a.layers_per_octave != b.layers_per_octave) {
    differ("detector layers per octave", std::to_string(a.layers_per_octave), std::to_string(b.layers_per_octave));
  }
  if (a.initial_sampling_step != b.initial_sampling_step) {
    differ("detector sampling step", std::to_string(a.initial_sampling_step), std::to_string(b.initial_sampling_step));
  }
  if (a.upright != b.upright) differ("upright detection", a.upright ? "on" : "off", b.upright ? "on" : "off");
  const BriefOptions& x = route.extractor.descriptor;
  const BriefOptions& y = options.descriptor;
  if (x.kernel_size != y.kernel_size) {
    differ("BRIEF smoothing kernel", std::to_string(x.kernel_size), std::to_string(y.kernel_size));
  }
  if (x.steered != y.steered) differ("steered BRIEF", x.steered ? "on" : "off", y.steered ? "on" : "off");
  const BriefPattern& px = x.pattern ? *x.pattern : DefaultBriefPattern();
  const BriefPattern& py = y.pattern ? *y.pattern : DefaultBriefPattern();
  if (px != py) {
    differ("BRIEF test pattern", x.pattern ? "custom" : "default", y.pattern ? "custom" : "default");
  }
  if (differences.empty()) return Status::Ok();
  std::string message = "the route was taught with other settings: ";
  for (std::size_t i = 0; i < differences.size(); ++i) message += (i ? "; " : "") + differences[i];
  return Status::FailedPrecondition(message);
}

// ---------------------------------------------------------------- writer

struct RouteWriter::Impl {
  internal::RouteFileLock lock;
  bool replace = false;  // the reserved file holds an old route, replaced at Create
  SqliteDatabase db;
  SqliteStatement insert;
  SqliteStatement insert_cue;
  RouteInfo info;
  int keyframes = 0;
  double last_timestamp = -INFINITY;
};

RouteWriter::RouteWriter() : impl_(std::make_unique<Impl>()) {}
RouteWriter::~RouteWriter() {
  if (impl_) Close();
}
RouteWriter::RouteWriter(RouteWriter&&) noexcept = default;
RouteWriter& RouteWriter::operator=(RouteWriter&&) noexcept = default;
int RouteWriter::keyframes() const { return impl_->keyframes; }

Status RouteWriter::Reserve(const std::string& path, bool overwrite) {
  Close();
  impl_ = std::make_unique<Impl>();  // a new route: nothing of the last one carries over
  if (path.empty()) return Status::InvalidArgument("route: no file name given");
  std::error_code error;
  const bool existed = std::filesystem::exists(path, error);
  if (existed && !overwrite) {
    return Status::FailedPrecondition(path +
                                      " already exists; it may hold a recorded route, so "
                                      "retrace will not overwrite it (choose another name)");
  }
  if (existed) {
    Status status = CheckReplaceable(path);
    if (!status.ok()) return status;
  }
  Status status = impl_->lock.Acquire(path);
  if (!status.ok()) return status;
  impl_->replace = existed;
  return Status::Ok();
}

Status RouteWriter::Create(const std::string& path, const RouteInfo& info, bool overwrite) {
  const bool reserved = impl_->lock.held() && impl_->lock.path() == path && !impl_->db.is_open();
  if (info.image_width <= 0 || info.image_height <= 0 ||
      std::int64_t{info.image_width} * info.image_height > kMaxImagePixels) {
    return Status::InvalidArgument("route: the camera resolution must be set, up to " +
                                   std::to_string(kMaxImagePixels / 1000000) + " MP (got " +
                                   std::to_string(info.image_width) + "x" + std::to_string(info.image_height) + ")");
  }
  Status status = info.extractor.Check();
  if (!status.ok()) return status.WithContext("route");
  if (!reserved) {
    status = Reserve(path, overwrite);
    if (!status.ok()) return status;
  }
  // The old route goes only now, in place: the file stays the locked one.
  if (impl_->replace) {
    status = impl_->lock.Truncate();
    if (!status.ok()) return status;
    std::error_code error;
    for (const std::string& file : {path + "-wal", path + "-shm"}) std::filesystem::remove(file, error);
    impl_->replace = false;
  }
  status = impl_->db.Open(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (!status.ok()) return status;
  // Small pages keep the slack after each 40 KB keyframe small; FULL
  // synchronous makes every committed keyframe survive power loss.
  status = impl_->db.Execute(
      "PRAGMA page_size = 1024; PRAGMA journal_mode = WAL; "
      "PRAGMA synchronous = FULL;");
  if (!status.ok()) return status;
  impl_->info = info;
  impl_->info.created = NowIso8601();
  if (impl_->info.retrace_version.empty()) impl_->info.retrace_version = "0.1.0";
  status =
      impl_->db.Execute("BEGIN IMMEDIATE; PRAGMA application_id = " + std::to_string(kRouteApplicationId) +
                        "; PRAGMA user_version = " + std::to_string(kRouteSchemaVersion) + ";" + kSchema + kIndexTable);
  if (!status.ok()) {
    impl_->db.Execute("ROLLBACK");
    return status;
  }
  SqliteStatement meta;
  status = meta.Prepare(impl_->db, "INSERT INTO meta(key, value) VALUES (?, ?)");
  if (!status.ok()) return status;
  std::map<std::string, std::string> header = internal::InfoToMeta(impl_->info);
  header[kHeaderChecksumKey] = std::to_string(internal::ChecksumHeader(header, kHeaderChecksumKey));
  for (const auto& [key, value] : header) {
    meta.Bind(1, key);
    meta.Bind(2, value);
    if (meta.Step() != SQLITE_DONE) {
      Status error_status = impl_->db.Error("cannot write the route header");
      impl_->db.Execute("ROLLBACK");
      return error_status;
    }
    meta.Reset();
  }
  status = impl_->db.Execute("COMMIT");
  if (!status.ok()) return status;
  status = impl_->insert.Prepare(impl_->db,
                                 "INSERT INTO keyframes(idx, timestamp, heading_deg, altitude_m, features, thumbnail, "
                                 "mean_intensity, ground_intensity, fields_checksum, features_checksum, "
                                 "thumbnail_checksum) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!status.ok()) return status;
  return impl_->insert_cue.Prepare(impl_->db, "INSERT INTO keyframe_cues(idx, cue, checksum) VALUES (?, ?, ?)");
}

Status RouteWriter::Append(const KeyframeRecord& keyframe) {
  Impl& impl = *impl_;
  if (!impl.db.is_open()) return Status::FailedPrecondition("route: Create() was not called (or it failed)");
  for (auto [name, value] :
       {std::pair{"mean_intensity", keyframe.mean_intensity}, {"ground_intensity", keyframe.ground_intensity}}) {
    if (!(value >= 0 && value <= 255)) {
      return Status::InvalidArgument("keyframe " + std::to_string(impl.keyframes) + ": " + name +
                                     " must be a grey level in [0, 255]; not recorded");
    }
  }
  for (auto [name, value] : {std::pair{"timestamp", keyframe.timestamp},
                             {"heading", keyframe.heading_deg},
                             {"altitude", keyframe.altitude_m}}) {
    if (!std::isfinite(value)) {
      return Status::InvalidArgument(std::string("keyframe ") + std::to_string(impl.keyframes) + ": " + name +
                                     " is not a finite number; not recorded");
    }
  }
  if (keyframe.timestamp < impl.last_timestamp) {
    return Status::InvalidArgument("keyframe " + std::to_string(impl.keyframes) +
                                   ": timestamp goes back in time; not recorded");
  }
  if (keyframe.features.image_width != impl.info.image_width ||
      keyframe.features.image_height != impl.info.image_height) {
    return Status::InvalidArgument(
        "keyframe " + std::to_string(impl.keyframes) + " comes from a " +
        std::to_string(keyframe.features.image_width) + "x" + std::to_string(keyframe.features.image_height) +
        " image; the route is " + std::to_string(impl.info.image_width) + "x" + std::to_string(impl.info.image_height));
  }
  std::vector<std::uint8_t> blob;
  Status status = internal::EncodeFeatures(keyframe.features, &blob);
  if (!status.ok()) return status;
  status = impl.db.Execute("BEGIN IMMEDIATE");
  if (!status.ok()) return status;
  const auto index = static_cast<std::int64_t>(impl.keyframes);
  impl.insert.Bind(1, index);
  impl.insert.Bind(2, keyframe.timestamp);
  impl.insert.Bind(3, keyframe.heading_deg);
  impl.insert.Bind(4, keyframe.altitude_m);
  impl.insert.Bind(5, std::span<const std::uint8_t>(blob));
  impl.insert.Bind(6, std::span<const std::uint8_t>(keyframe.thumbnail_jpeg));
  impl.insert.Bind(7, keyframe.mean_intensity);
  impl.insert.Bind(8, keyframe.ground_intensity);
  impl.insert.Bind(
      9, internal::ChecksumKeyframeFields(index, keyframe.timestamp, keyframe.heading_deg, keyframe.altitude_m,
                                          keyframe.mean_intensity, keyframe.ground_intensity));
  impl.insert.Bind(10, internal::ChecksumBytes(RoutePart::kFeatures, index, blob));
  impl.insert.Bind(11, internal::ChecksumBytes(RoutePart::kThumbnail, index, keyframe.thumbnail_jpeg));
  int rc = impl.insert.Step();
  impl.insert.Reset();
  if (rc == SQLITE_DONE && !keyframe.heading_cue.empty()) {
    impl.insert_cue.Bind(1, index);
    impl.insert_cue.Bind(2, std::span<const std::uint8_t>(keyframe.heading_cue));
    impl.insert_cue.Bind(3, internal::ChecksumBytes(RoutePart::kHeadingCue, index, keyframe.heading_cue));
    rc = impl.insert_cue.Step();
    impl.insert_cue.Reset();
  }
  if (rc != SQLITE_DONE) {
    status = impl.db.Error("cannot record keyframe " + std::to_string(impl.keyframes));
    impl.db.Execute("ROLLBACK");
    return status;
  }
  status = impl.db.Execute("COMMIT");
  if (!status.ok()) {
    impl.db.Execute("ROLLBACK");
    return status;
  }
  ++impl.keyframes;
  impl.last_timestamp = keyframe.timestamp;
  return Status::Ok();
}

Status RouteWriter::WriteIndex(const KeyframeIndexData& index) {
  Impl& impl = *impl_;
  if (!impl.db.is_open()) return Status::FailedPrecondition("route: Create() was not called (or it failed)");
  if (static_cast<int>(index.keyframe_words.size()) != impl.keyframes) {
    return Status::InvalidArgument("route: the index covers " + std::to_string(index.keyframe_words.size()) +
                                   " keyframes but the route has " + std::to_string(impl.keyframes));
  }
  Status status = impl.db.Execute("BEGIN IMMEDIATE");
  if (!status.ok()) return status;
  status = WriteIndexRow(impl.db, index, kRouteSchemaVersion);
  if (status.ok()) status = impl.db.Execute("COMMIT");
  if (!status.ok()) impl.db.Execute("ROLLBACK");
  return status;
}

Status RouteWriter::Close() {
  Impl& impl = *impl_;
  if (!impl.db.is_open()) {
    impl.lock.Release();
    impl.replace = false;
    return Status::Ok();
  }
  impl.insert.Finalize();
  impl.insert_cue.Finalize();
  // Fold the WAL into the main file so the route is one self-contained file.
  Status status = impl.db.Execute("PRAGMA wal_checkpoint(TRUNCATE); PRAGMA journal_mode = DELETE;");
  impl.db.Close();
  impl.lock.Release();
  return status;
}
Status CacheRouteIndex(const std::string& path, const KeyframeIndexData& index,
                       const std::vector<double>& mean_intensity) {
  SqliteDatabase db;
  Status status = db.Open(path, SQLITE_OPEN_READWRITE);
  if (!status.ok()) return status;
  std::int64_t application_id = 0, version = 0;
  status = internal::PragmaInt(db, "application_id", &application_id);
  if (status.ok()) status = internal::PragmaInt(db, "user_version", &version);
  if (!status.ok()) return status;
  if (application_id != kRouteApplicationId || version < 1 || version > kRouteSchemaVersion) {
    return Status::FailedPrecondition(path + " is not a route this retrace can upgrade");
  }
  status = db.Execute("BEGIN IMMEDIATE");
  if (!status.ok()) return status;
  auto fail = [&db](Status error) {
    db.Execute("ROLLBACK");
    return error;
  };
  SqliteStatement count;
  status = count.Prepare(db, "SELECT COUNT(*) FROM keyframes");
  if (!status.ok() || count.Step() != SQLITE_ROW) return fail(db.Error("cannot count keyframes"));
  const std::int64_t keyframes = count.ColumnInt(0);
  count.Finalize();
  if (keyframes != static_cast<std::int64_t>(index.keyframe_words.size())) {
    return fail(Status::FailedPrecondition(path + " changed: it has " + std::to_string(keyframes) +
                                           " keyframes, the index covers " +
                                           std::to_string(index.keyframe_words.size())));
  }
  if (version == 1) {
    if (mean_intensity.size() != index.keyframe_words.size()) {
      return fail(Status::InvalidArgument("route upgrade: one brightness per keyframe is needed"));
    }
    status = db.Execute(std::string(kUpgradeFrom1) + kIndexTable + "PRAGMA user_version = 2;");
    if (!status.ok()) return fail(status);
    SqliteStatement update;
    status = update.Prepare(db, "UPDATE keyframes SET mean_intensity = ? WHERE idx = ?");
    if (!status.ok()) return fail(status);
    for (std::size_t k = 0; k < mean_intensity.size(); ++k) {
      update.Bind(1, mean_intensity[k]);
      update.Bind(2, static_cast<std::int64_t>(k));
      if (update.Step() != SQLITE_DONE)
        return fail(db.Error("cannot store keyframe " + std::to_string(k) + "'s brightness"));
      update.Reset();
    }
  }
  status = WriteIndexRow(db, index, version == 1 ? 2 : static_cast<int>(version));
  if (!status.ok()) return fail(status);
  status = db.Execute("COMMIT");
  if (!status.ok()) return fail(status);
  return db.Execute("PRAGMA wal_checkpoint(TRUNCATE)");
}

}  // namespace retrace
