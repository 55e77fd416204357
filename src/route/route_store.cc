#include "retrace/route/route_store.h"

#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "retrace/core/image.h"
#include "src/route/feature_codec.h"
#include "src/route/index_codec.h"
#include "src/route/route_lock.h"
#include "src/route/sqlite.h"

namespace retrace {
namespace {

using internal::SqliteDatabase;
using internal::SqliteStatement;

// 'RTRC': marks an SQLite file as a retrace route.
constexpr std::int64_t kApplicationId = 0x52545243;

// mean_intensity stands before the blobs: a column after a 40 KB blob lies
// in its overflow pages, so reading every keyframe's metadata would read the
// whole file (400 MB at 10 000 keyframes). An upgraded schema-1 file has it
// last (ALTER TABLE appends), which only makes its start slower.
constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL) WITHOUT ROWID;
CREATE TABLE keyframes(
  idx INTEGER PRIMARY KEY,
  timestamp REAL NOT NULL,
  heading_deg REAL NOT NULL,
  altitude_m REAL NOT NULL,
  mean_intensity REAL,
  features BLOB NOT NULL,
  thumbnail BLOB);
CREATE TABLE keyframe_cues(idx INTEGER PRIMARY KEY, cue BLOB NOT NULL);
)sql";

// Part of kSchema, and of what schema 2 added to a schema-1 file.
constexpr const char* kIndexTable = R"sql(
CREATE TABLE keyframe_index(
  id INTEGER PRIMARY KEY CHECK (id = 0),
  keyframes INTEGER NOT NULL,
  options TEXT NOT NULL,
  vocabulary BLOB NOT NULL,
  words BLOB NOT NULL);
)sql";

// What schema 2 added to a schema-1 file (CacheRouteIndex), kIndexTable besides.
constexpr const char* kUpgradeFrom1 = "ALTER TABLE keyframes ADD COLUMN mean_intensity REAL;";

// One row, replaced whole: the index always matches the keyframes it names.
Status WriteIndexRow(const SqliteDatabase& db, const KeyframeIndexData& index) {
  std::vector<std::uint8_t> vocabulary, words;
  internal::EncodeVocabulary(index.vocabulary, &vocabulary);
  internal::EncodeKeyframeWords(index.keyframe_words, &words);
  SqliteStatement insert;
  Status status = insert.Prepare(db, "INSERT OR REPLACE INTO keyframe_index(id, keyframes, options, vocabulary, words) "
                                     "VALUES (0, ?, ?, ?, ?)");
  if (!status.ok()) return status;
  insert.Bind(1, static_cast<std::int64_t>(index.keyframe_words.size()));
  insert.Bind(2, internal::EncodeIndexOptions(index.options));
  insert.Bind(3, std::span<const std::uint8_t>(vocabulary));
  insert.Bind(4, std::span<const std::uint8_t>(words));
  if (insert.Step() != SQLITE_DONE) return db.Error("cannot store the keyframe index");
  return Status::Ok();
}

std::string PatternHex(const BriefPattern& pattern) {
  static const char* kHex = "0123456789abcdef";
  std::string hex;
  for (const BriefTest& t : pattern) {
    for (std::int8_t v : {t.x1, t.y1, t.x2, t.y2}) {
      const auto byte = static_cast<std::uint8_t>(v);
      hex += kHex[byte >> 4];
      hex += kHex[byte & 15];
    }
  }
  return hex;
}

bool ParsePatternHex(const std::string& hex, BriefPattern* pattern) {
  if (hex.size() != static_cast<std::size_t>(kBriefTests) * 8) return false;
  auto nibble = [](char c) {
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
  };
  for (int k = 0; k < kBriefTests; ++k) {
    std::int8_t v[4];
    for (int i = 0; i < 4; ++i) {
      const int hi = nibble(hex[8 * k + 2 * i]), lo = nibble(hex[8 * k + 2 * i + 1]);
      if (hi < 0 || lo < 0) return false;
      v[i] = static_cast<std::int8_t>(static_cast<std::uint8_t>(hi * 16 + lo));
    }
    (*pattern)[static_cast<std::size_t>(k)] = {v[0], v[1], v[2], v[3]};
  }
  return true;
}

std::map<std::string, std::string> InfoToMeta(const RouteInfo& info) {
  const FastHessianOptions& d = info.extractor.detector;
  const BriefOptions& b = info.extractor.descriptor;
  std::map<std::string, std::string> meta = {
      {"image_width", std::to_string(info.image_width)},
      {"image_height", std::to_string(info.image_height)},
      {"created", info.created},
      {"retrace_version", info.retrace_version},
      {"detector.hessian_threshold", std::to_string(d.hessian_threshold)},
      {"detector.octaves", std::to_string(d.octaves)},
      {"detector.layers_per_octave", std::to_string(d.layers_per_octave)},
      {"detector.initial_sampling_step", std::to_string(d.initial_sampling_step)},
      {"detector.upright", d.upright ? "1" : "0"},
      {"detector.max_keypoints", std::to_string(d.max_keypoints)},
      {"descriptor.bytes", std::to_string(b.bytes)},
      {"descriptor.patch_size", std::to_string(b.patch_size)},
      {"descriptor.kernel_size", std::to_string(b.kernel_size)},
      {"descriptor.steered", b.steered ? "1" : "0"},
      {"descriptor.pattern", b.pattern ? PatternHex(*b.pattern) : "default"},
  };
  for (const auto& [key, value] : info.metadata) meta["meta." + key] = value;
  return meta;
}

Status MetaToInfo(const std::map<std::string, std::string>& meta, RouteInfo* info) {
  auto need = [&](const std::string& key, std::string* value) {
    auto it = meta.find(key);
    if (it == meta.end()) return Status::CorruptData("route lacks the '" + key + "' setting");
    *value = it->second;
    return Status::Ok();
  };
  auto number = [&](const std::string& key, double* value) {
    std::string text;
    Status status = need(key, &text);
    if (!status.ok()) return status;
    std::istringstream in(text);
    if (!(in >> *value) || !std::isfinite(*value)) {
      return Status::CorruptData("route setting '" + key + "' is not a number: '" + text + "'");
    }
    return Status::Ok();
  };
  double width, height, threshold, octaves, layers, step, upright, cap, bytes, patch, kernel, steered;
  for (auto [key, value] :
       {std::pair{"image_width", &width}, {"image_height", &height},
        {"detector.hessian_threshold", &threshold}, {"detector.octaves", &octaves},
        {"detector.layers_per_octave", &layers}, {"detector.initial_sampling_step", &step},
        {"detector.upright", &upright}, {"detector.max_keypoints", &cap},
        {"descriptor.bytes", &bytes}, {"descriptor.patch_size", &patch},
        {"descriptor.kernel_size", &kernel}, {"descriptor.steered", &steered}}) {
    Status status = number(key, value);
    if (!status.ok()) return status;
    // Every setting but the threshold becomes an int: a crafted 1e10
    // would wrap (or be undefined) in the cast.
    if (value != &threshold && (*value < -1e9 || *value > 1e9 || *value != std::floor(*value))) {
      return Status::CorruptData(std::string("route setting '") + key + "' is not a whole number of a sane size: " +
                                 meta.at(key));
    }
  }
  // The camera size sets every frame's resize: a forged one (65535 x
  // 24576) would make each frame gigapixels.
  if (width < 1 || height < 1 || width * height > static_cast<double>(kMaxImagePixels)) {
    return Status::CorruptData("route's camera size " + meta.at("image_width") + "x" + meta.at("image_height") +
                               " is not a camera's (1 to " + std::to_string(kMaxImagePixels / 1000000) + " MP)");
  }
  info->image_width = static_cast<int>(width);
  info->image_height = static_cast<int>(height);
  FastHessianOptions& d = info->extractor.detector;
  d.hessian_threshold = threshold;
  d.octaves = static_cast<int>(octaves);
  d.layers_per_octave = static_cast<int>(layers);
  d.initial_sampling_step = static_cast<int>(step);
  d.upright = upright != 0;
  d.max_keypoints = static_cast<int>(cap);
  BriefOptions& b = info->extractor.descriptor;
  b.bytes = static_cast<int>(bytes);
  b.patch_size = static_cast<int>(patch);
  b.kernel_size = static_cast<int>(kernel);
  b.steered = steered != 0;
  std::string pattern;
  Status status = need("descriptor.pattern", &pattern);
  if (!status.ok()) return status;
  if (pattern != "default") {
    auto parsed = std::make_shared<BriefPattern>();
    if (!ParsePatternHex(pattern, parsed.get())) {
      return Status::CorruptData("route's BRIEF pattern is not 256 tests in hex");
    }
    b.pattern = parsed;
  }
  status = info->extractor.Check();
  if (!status.ok()) return Status::CorruptData("route's feature options are invalid: " + status.message());
  if (info->image_width <= 0 || info->image_height <= 0) {
    return Status::CorruptData("route's image size is not positive");
  }
  auto text = [&](const char* key) {
    auto it = meta.find(key);
    return it == meta.end() ? std::string() : it->second;
  };
  info->created = text("created");
  info->retrace_version = text("retrace_version");
  for (const auto& [key, value] : meta) {
    if (key.rfind("meta.", 0) == 0) info->metadata[key.substr(5)] = value;
  }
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
  if (!in || std::memcmp(head.data(), "SQLite format 3", 16) != 0 || id != kApplicationId) {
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

Status PragmaInt(const SqliteDatabase& db, const std::string& pragma, std::int64_t* value) {
  SqliteStatement statement;
  Status status = statement.Prepare(db, "PRAGMA " + pragma);
  if (!status.ok()) return status;
  if (statement.Step() != SQLITE_ROW) return db.Error("cannot read " + pragma);
  *value = statement.ColumnInt(0);
  return Status::Ok();
}

}  // namespace

Status CheckRouteCompatible(const RouteInfo& route, const FeatureExtractorOptions& options,
                            int image_width, int image_height) {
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
    differ("detector sampling step", std::to_string(a.initial_sampling_step),
           std::to_string(b.initial_sampling_step));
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
    return Status::FailedPrecondition(path + " already exists; it may hold a recorded route, so "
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
  status = impl_->db.Execute("PRAGMA page_size = 1024; PRAGMA journal_mode = WAL; "
                             "PRAGMA synchronous = FULL;");
  if (!status.ok()) return status;
  impl_->info = info;
  impl_->info.created = NowIso8601();
  if (impl_->info.retrace_version.empty()) impl_->info.retrace_version = "0.1.0";
  status = impl_->db.Execute("BEGIN IMMEDIATE; PRAGMA application_id = " + std::to_string(kApplicationId) +
                             "; PRAGMA user_version = " + std::to_string(kRouteSchemaVersion) + ";" + kSchema +
                             kIndexTable);
  if (!status.ok()) {
    impl_->db.Execute("ROLLBACK");
    return status;
  }
  SqliteStatement meta;
  status = meta.Prepare(impl_->db, "INSERT INTO meta(key, value) VALUES (?, ?)");
  if (!status.ok()) return status;
  for (const auto& [key, value] : InfoToMeta(impl_->info)) {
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
                                 "INSERT INTO keyframes(idx, timestamp, heading_deg, altitude_m, "
                                 "features, thumbnail, mean_intensity) VALUES (?, ?, ?, ?, ?, ?, ?)");
  if (!status.ok()) return status;
  return impl_->insert_cue.Prepare(impl_->db, "INSERT INTO keyframe_cues(idx, cue) VALUES (?, ?)");
}

Status RouteWriter::Append(const KeyframeRecord& keyframe) {
  Impl& impl = *impl_;
  if (!impl.db.is_open()) return Status::FailedPrecondition("route: Create() was not called (or it failed)");
  if (!(keyframe.mean_intensity >= 0 && keyframe.mean_intensity <= 255)) {
    return Status::InvalidArgument("keyframe " + std::to_string(impl.keyframes) +
                                   ": mean_intensity must be a grey level in [0, 255]; not recorded");
  }
  for (auto [name, value] : {std::pair{"timestamp", keyframe.timestamp},
                             {"heading", keyframe.heading_deg}, {"altitude", keyframe.altitude_m}}) {
    if (!std::isfinite(value)) {
      return Status::InvalidArgument(std::string("keyframe ") + std::to_string(impl.keyframes) + ": " +
                                     name + " is not a finite number; not recorded");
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
        std::to_string(keyframe.features.image_width) + "x" +
        std::to_string(keyframe.features.image_height) + " image; the route is " +
        std::to_string(impl.info.image_width) + "x" + std::to_string(impl.info.image_height));
  }
  std::vector<std::uint8_t> blob;
  Status status = internal::EncodeFeatures(keyframe.features, &blob);
  if (!status.ok()) return status;
  status = impl.db.Execute("BEGIN IMMEDIATE");
  if (!status.ok()) return status;
  impl.insert.Bind(1, static_cast<std::int64_t>(impl.keyframes));
  impl.insert.Bind(2, keyframe.timestamp);
  impl.insert.Bind(3, keyframe.heading_deg);
  impl.insert.Bind(4, keyframe.altitude_m);
  impl.insert.Bind(5, std::span<const std::uint8_t>(blob));
  impl.insert.Bind(6, std::span<const std::uint8_t>(keyframe.thumbnail_jpeg));
  impl.insert.Bind(7, keyframe.mean_intensity);
  int rc = impl.insert.Step();
  impl.insert.Reset();
  if (rc == SQLITE_DONE && !keyframe.heading_cue.empty()) {
    impl.insert_cue.Bind(1, static_cast<std::int64_t>(impl.keyframes));
    impl.insert_cue.Bind(2, std::span<const std::uint8_t>(keyframe.heading_cue));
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
  status = WriteIndexRow(impl.db, index);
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

// ---------------------------------------------------------------- reader

namespace {

// A keyframe's brightness: NULL (a keyframe a schema-1 route had when it was
// upgraded) is unknown, anything but a grey level is corrupt.
Status ReadMean(const SqliteStatement& select, int column, int index, double* mean) {
  *mean = select.ColumnIsNull(column) ? 0 : select.ColumnDouble(column);
  if (!(*mean >= 0 && *mean <= 255)) {
    *mean = 0;
    return Status::CorruptData("keyframe " + std::to_string(index) + "'s mean_intensity is not a grey level");
  }
  return Status::Ok();
}

}  // namespace

struct RouteReader::Impl {
  SqliteDatabase db;
  RouteInfo info;
  int keyframes = 0;
  int version = 0;

  Status CheckIndex(int index) const;
  // One column of keyframe `index`, stepped to its row.
  Status SelectColumn(int index, const char* column, SqliteStatement* select) const;
  Status DecodeChecked(int index, std::span<const std::uint8_t> blob, FeatureSet* features) const;
};

RouteReader::RouteReader() : impl_(std::make_unique<Impl>()) {}
RouteReader::~RouteReader() = default;
RouteReader::RouteReader(RouteReader&&) noexcept = default;
RouteReader& RouteReader::operator=(RouteReader&&) noexcept = default;
const RouteInfo& RouteReader::info() const { return impl_->info; }
int RouteReader::keyframes() const { return impl_->keyframes; }
int RouteReader::schema_version() const { return impl_->version; }

Status RouteReader::Open(const std::string& path) {
  impl_ = std::make_unique<Impl>();
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return Status::NotFound("no such route file: " + path);
  if (std::filesystem::is_directory(path, error)) {
    return Status::InvalidArgument(path + " is a folder, not a route file");
  }
  // Read-write so that a WAL left by a killed teach can be read (SQLite
  // needs its -shm index); nothing is written.
  // An empty file is no SQLite file of anyone's: most likely a teach
  // killed before it wrote anything.
  if (std::filesystem::file_size(path, error) == 0 && !error) {
    return Status::CorruptData(path + " is empty: not a route (a teach that ended before its first keyframe "
                                      "leaves such a file)");
  }
  Status status = impl_->db.Open(path, SQLITE_OPEN_READWRITE);
  if (!status.ok()) status = impl_->db.Open(path, SQLITE_OPEN_READONLY);
  if (!status.ok()) return status;
  std::int64_t application_id = 0, version = 0;
  status = PragmaInt(impl_->db, "application_id", &application_id);
  if (!status.ok()) {
    return Status::CorruptData(path + " is not a retrace route: " + status.message());
  }
  if (application_id != kApplicationId) {
    return Status::CorruptData(path + " is an SQLite file of another application, not a retrace route");
  }
  status = PragmaInt(impl_->db, "user_version", &version);
  if (!status.ok()) return status;
  if (version > kRouteSchemaVersion) {
    return Status::FailedPrecondition(path + " was written by a newer retrace (route schema " +
                                      std::to_string(version) + "; this one reads up to " +
                                      std::to_string(kRouteSchemaVersion) + "); upgrade retrace");
  }
  if (version < 1) return Status::CorruptData(path + " has no route schema version");
  impl_->version = static_cast<int>(version);
  SqliteStatement meta;
  status = meta.Prepare(impl_->db, "SELECT key, value FROM meta");
  if (!status.ok()) return Status::CorruptData(path + ": the route header is unreadable (" + status.message() + ")");
  std::map<std::string, std::string> entries;
  int rc;
  while ((rc = meta.Step()) == SQLITE_ROW) entries[meta.ColumnText(0)] = meta.ColumnText(1);
  if (rc != SQLITE_DONE) return impl_->db.Error("cannot read the route header");
  status = MetaToInfo(entries, &impl_->info);
  if (!status.ok()) return status.WithContext(path);
  SqliteStatement count;
  status = count.Prepare(impl_->db, "SELECT COUNT(*), COALESCE(MAX(idx), -1) FROM keyframes");
  if (!status.ok()) return Status::CorruptData(path + ": keyframe table unreadable (" + status.message() + ")");
  if (count.Step() != SQLITE_ROW) return impl_->db.Error("cannot count keyframes");
  impl_->keyframes = static_cast<int>(count.ColumnInt(0));
  if (count.ColumnInt(1) != impl_->keyframes - 1) {
    return Status::CorruptData(path + ": keyframe numbers have gaps");
  }
  return Status::Ok();
}

Status RouteReader::Impl::CheckIndex(int index) const {
  if (!db.is_open()) return Status::FailedPrecondition("route: Open() was not called (or it failed)");
  if (index < 0 || index >= keyframes) {
    return Status::InvalidArgument("keyframe " + std::to_string(index) + " is not in the route (0-" +
                                   std::to_string(keyframes - 1) + ")");
  }
  return Status::Ok();
}

Status RouteReader::Impl::SelectColumn(int index, const char* column, SqliteStatement* select) const {
  Status status = CheckIndex(index);
  if (!status.ok()) return status;
  status = select->Prepare(db, std::string("SELECT ") + column + " FROM keyframes WHERE idx = ?");
  if (!status.ok()) return status;
  select->Bind(1, static_cast<std::int64_t>(index));
  if (select->Step() != SQLITE_ROW) return db.Error("cannot read keyframe " + std::to_string(index));
  return Status::Ok();
}

Status RouteReader::Impl::DecodeChecked(int index, std::span<const std::uint8_t> blob, FeatureSet* features) const {
  Status status = internal::DecodeFeatures(blob, features);
  if (!status.ok()) return status.WithContext("keyframe " + std::to_string(index));
  if (features->image_width != info.image_width || features->image_height != info.image_height) {
    return Status::CorruptData("keyframe " + std::to_string(index) + " is not the route's image size");
  }
  return Status::Ok();
}

Status RouteReader::ReadFeatures(int index, FeatureSet* features) const {
  *features = FeatureSet{};
  SqliteStatement select;
  Status status = impl_->SelectColumn(index, "features", &select);
  if (!status.ok()) return status;
  status = impl_->DecodeChecked(index, select.ColumnBlob(0), features);
  if (!status.ok()) *features = FeatureSet{};  // never half a keyframe
  return status;
}

Status RouteReader::Read(int index, KeyframeRecord* keyframe) const {
  *keyframe = KeyframeRecord{};
  Status status = impl_->CheckIndex(index);
  if (!status.ok()) return status;
  SqliteStatement select;
  status = select.Prepare(impl_->db, impl_->version >= 2 ? "SELECT timestamp, heading_deg, altitude_m, features, "
                                                           "thumbnail, mean_intensity FROM keyframes WHERE idx = ?"
                                                         : "SELECT timestamp, heading_deg, altitude_m, features, "
                                                           "thumbnail, 0 FROM keyframes WHERE idx = ?");
  if (!status.ok()) return status;
  select.Bind(1, static_cast<std::int64_t>(index));
  if (select.Step() != SQLITE_ROW) return impl_->db.Error("cannot read keyframe " + std::to_string(index));
  keyframe->index = index;
  keyframe->timestamp = select.ColumnDouble(0);
  keyframe->heading_deg = select.ColumnDouble(1);
  keyframe->altitude_m = select.ColumnDouble(2);
  status = impl_->DecodeChecked(index, select.ColumnBlob(3), &keyframe->features);
  if (!status.ok()) return status;
  for (double v : {keyframe->timestamp, keyframe->heading_deg, keyframe->altitude_m}) {
    if (!std::isfinite(v)) return Status::CorruptData("keyframe " + std::to_string(index) + " has non-finite telemetry");
  }
  const auto thumbnail = select.ColumnBlob(4);
  keyframe->thumbnail_jpeg.assign(thumbnail.begin(), thumbnail.end());
  status = ReadMean(select, 5, index, &keyframe->mean_intensity);
  if (!status.ok()) return status;
  status = ReadHeadingCue(index, &keyframe->heading_cue);
  return status.code() == StatusCode::kNotFound ? Status::Ok() : status;
}

Status RouteReader::ReadAllMeta(std::vector<KeyframeMeta>* meta) const {
  meta->clear();
  if (!impl_->db.is_open()) return Status::FailedPrecondition("route: Open() was not called (or it failed)");
  SqliteStatement select;
  Status status = select.Prepare(impl_->db, impl_->version >= 2
                                                ? "SELECT idx, timestamp, heading_deg, altitude_m, mean_intensity "
                                                  "FROM keyframes ORDER BY idx"
                                                : "SELECT idx, timestamp, heading_deg, altitude_m, 0 "
                                                  "FROM keyframes ORDER BY idx");
  if (!status.ok()) return status;
  meta->reserve(static_cast<std::size_t>(impl_->keyframes));
  int rc;
  while ((rc = select.Step()) == SQLITE_ROW) {
    const int index = static_cast<int>(select.ColumnInt(0));
    if (index != static_cast<int>(meta->size())) {
      return Status::CorruptData("keyframe numbers have gaps at " + std::to_string(meta->size()));
    }
    KeyframeMeta m{select.ColumnDouble(1), select.ColumnDouble(2), select.ColumnDouble(3), 0};
    for (double v : {m.timestamp, m.heading_deg, m.altitude_m}) {
      if (!std::isfinite(v)) return Status::CorruptData("keyframe " + std::to_string(index) + " has non-finite telemetry");
    }
    status = ReadMean(select, 4, index, &m.mean_intensity);
    if (!status.ok()) return status;
    meta->push_back(m);
  }
  if (rc != SQLITE_DONE) return impl_->db.Error("cannot read the keyframes' metadata");
  if (static_cast<int>(meta->size()) != impl_->keyframes) {
    return Status::CorruptData("the route changed while it was read (" + std::to_string(meta->size()) + " of " +
                               std::to_string(impl_->keyframes) + " keyframes)");
  }
  return Status::Ok();
}

Status RouteReader::ReadThumbnail(int index, std::vector<std::uint8_t>* jpeg) const {
  jpeg->clear();
  SqliteStatement select;
  Status status = impl_->SelectColumn(index, "thumbnail", &select);
  if (!status.ok()) return status;
  const auto blob = select.ColumnBlob(0);
  jpeg->assign(blob.begin(), blob.end());
  return Status::Ok();
}

Status RouteReader::ReadHeadingCue(int index, std::vector<std::uint8_t>* cue) const {
  cue->clear();
  Status status = impl_->CheckIndex(index);
  if (!status.ok()) return status;
  if (impl_->version < 3) {
    return Status::NotFound("the route (schema " + std::to_string(impl_->version) + ") stores no heading cues");
  }
  SqliteStatement select;
  status = select.Prepare(impl_->db, "SELECT cue FROM keyframe_cues WHERE idx = ?");
  if (!status.ok()) return Status::CorruptData("the heading cue table is unreadable (" + status.message() + ")");
  select.Bind(1, static_cast<std::int64_t>(index));
  const int rc = select.Step();
  if (rc == SQLITE_DONE) return Status::NotFound("keyframe " + std::to_string(index) + " has no heading cue");
  if (rc != SQLITE_ROW) return impl_->db.Error("cannot read keyframe " + std::to_string(index) + "'s heading cue");
  const auto blob = select.ColumnBlob(0);
  cue->assign(blob.begin(), blob.end());
  return Status::Ok();
}

namespace {

// One integer from the heading cue table over the route's keyframes (a
// count, or whether any exists); 0 for a route older than schema 3.
Status CueTableInteger(const SqliteDatabase& db, int version, int keyframes, const char* sql, const char* what,
                       std::int64_t* value) {
  *value = 0;
  if (!db.is_open()) return Status::FailedPrecondition("route: Open() was not called (or it failed)");
  if (version < 3) return Status::Ok();
  SqliteStatement select;
  Status status = select.Prepare(db, sql);
  if (!status.ok()) return Status::CorruptData("the heading cue table is unreadable (" + status.message() + ")");
  select.Bind(1, static_cast<std::int64_t>(keyframes));
  if (select.Step() != SQLITE_ROW) return db.Error(what);
  *value = select.ColumnInt(0);
  return Status::Ok();
}

}  // namespace

Status RouteReader::CountHeadingCues(int* count) const {
  std::int64_t value = 0;
  const Status status =
      CueTableInteger(impl_->db, impl_->version, impl_->keyframes,
                      "SELECT COUNT(*) FROM keyframe_cues WHERE idx >= 0 AND idx < ?", "cannot count the heading cues",
                      &value);
  *count = static_cast<int>(value);
  return status;
}

Status RouteReader::HasHeadingCues(bool* any) const {
  std::int64_t value = 0;
  const Status status = CueTableInteger(impl_->db, impl_->version, impl_->keyframes,
                                        "SELECT EXISTS(SELECT 1 FROM keyframe_cues WHERE idx >= 0 AND idx < ?)",
                                        "cannot read the heading cue table", &value);
  *any = value != 0;
  return status;
}

Status RouteReader::ReadIndex(KeyframeIndexData* index) const {
  *index = KeyframeIndexData{};
  if (!impl_->db.is_open()) return Status::FailedPrecondition("route: Open() was not called (or it failed)");
  if (impl_->version < 2) return Status::NotFound("the route (schema 1) stores no keyframe index");
  SqliteStatement select;
  Status status = select.Prepare(impl_->db, "SELECT keyframes, options, vocabulary, words FROM keyframe_index WHERE id = 0");
  if (!status.ok()) return Status::CorruptData("the keyframe index table is unreadable (" + status.message() + ")");
  const int rc = select.Step();
  if (rc == SQLITE_DONE) return Status::NotFound("the route stores no keyframe index (its teach did not finish)");
  if (rc != SQLITE_ROW) return impl_->db.Error("cannot read the keyframe index");
  const std::int64_t keyframes = select.ColumnInt(0);
  if (keyframes != impl_->keyframes) {
    return Status::CorruptData("the stored keyframe index covers " + std::to_string(keyframes) +
                               " keyframes but the route has " + std::to_string(impl_->keyframes));
  }
  status = internal::DecodeIndexOptions(select.ColumnText(1), &index->options);
  if (status.ok()) status = internal::DecodeVocabulary(select.ColumnBlob(2), &index->vocabulary);
  if (status.ok()) status = internal::DecodeKeyframeWords(select.ColumnBlob(3), impl_->keyframes, &index->keyframe_words);
  if (!status.ok()) *index = KeyframeIndexData{};
  return status;
}

Status CacheRouteIndex(const std::string& path, const KeyframeIndexData& index,
                       const std::vector<double>& mean_intensity) {
  SqliteDatabase db;
  Status status = db.Open(path, SQLITE_OPEN_READWRITE);
  if (!status.ok()) return status;
  std::int64_t application_id = 0, version = 0;
  status = PragmaInt(db, "application_id", &application_id);
  if (status.ok()) status = PragmaInt(db, "user_version", &version);
  if (!status.ok()) return status;
  if (application_id != kApplicationId || version < 1 || version > kRouteSchemaVersion) {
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
      if (update.Step() != SQLITE_DONE) return fail(db.Error("cannot store keyframe " + std::to_string(k) + "'s brightness"));
      update.Reset();
    }
  }
  status = WriteIndexRow(db, index);
  if (!status.ok()) return fail(status);
  status = db.Execute("COMMIT");
  if (!status.ok()) return fail(status);
  return db.Execute("PRAGMA wal_checkpoint(TRUNCATE)");
}

}  // namespace retrace
