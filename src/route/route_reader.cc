#include <cmath>
#include <filesystem>
#include <optional>
#include <string>

#include "retrace/route/route_store.h"
#include "src/route/feature_codec.h"
#include "src/route/index_codec.h"
#include "src/route/record_checksum.h"
#include "src/route/route_schema.h"
#include "src/route/sqlite.h"

namespace retrace {

using internal::kChecksumSchema;
using internal::kGroundIntensitySchema;
using internal::kHeaderChecksumKey;
using internal::kRouteApplicationId;
using internal::RouteChecksum;
using internal::RoutePart;
using internal::SqliteDatabase;
using internal::SqliteStatement;

namespace {

constexpr const char* kDamaged =
    ": the route file is damaged (retrace inspect --verify lists every damaged record; teach the route again)";

// Whether the checksum in `column` matches `actual`; a route before schema 4
// has none to check.
Status VerifyChecksum(bool checksummed, const SqliteStatement& select, int column, RouteChecksum actual,
                      const std::string& what) {
  if (!checksummed) return Status::Ok();
  if (!select.ColumnIsNumber(column)) return Status::CorruptData(what + ": no checksum" + kDamaged);
  if (select.ColumnInt(column) != actual) return Status::CorruptData(what + ": checksum mismatch" + kDamaged);
  return Status::Ok();
}

// A keyframe's REAL: text where a number belongs would read back as 0.
Status ReadReal(const SqliteStatement& select, int column, int index, const char* name, double* value) {
  if (!select.ColumnIsNumber(column)) {
    return Status::CorruptData("keyframe " + std::to_string(index) + "'s " + name + " is not a number" + kDamaged);
  }
  *value = select.ColumnDouble(column);
  if (!std::isfinite(*value)) {
    return Status::CorruptData("keyframe " + std::to_string(index) + "'s " + name + " is not finite" + kDamaged);
  }
  return Status::Ok();
}

// A keyframe's brightness (`name`: mean_intensity, ground_intensity): NULL
// (a keyframe a schema-1 route had when it was upgraded, or a route before
// the column) is unknown, anything but a grey level is corrupt.
Status ReadGreyLevel(const SqliteStatement& select, int column, int index, const char* name, double* level) {
  *level = 0;
  if (select.ColumnIsNull(column)) return Status::Ok();
  Status status = ReadReal(select, column, index, name, level);
  if (status.ok() && !(*level >= 0 && *level <= 255)) {
    status = Status::CorruptData("keyframe " + std::to_string(index) + "'s " + name + " is not a grey level");
  }
  if (!status.ok()) *level = 0;
  return status;
}

// The columns ReadFields reads, in its order, for a route of `version`.
const char* FieldColumns(int version) {
  return version >= kGroundIntensitySchema
             ? "timestamp, heading_deg, altitude_m, mean_intensity, ground_intensity, fields_checksum"
         : version >= kChecksumSchema ? "timestamp, heading_deg, altitude_m, mean_intensity, NULL, fields_checksum"
         : version >= 2               ? "timestamp, heading_deg, altitude_m, mean_intensity, NULL, NULL"
                                      : "timestamp, heading_deg, altitude_m, NULL, NULL, NULL";
}

// Keyframe `index`'s fields from the six columns FieldColumns names,
// starting at `first`, in a route of `version`.
Status ReadFields(const SqliteStatement& select, int first, int index, int version, KeyframeMeta* meta) {
  Status status = ReadReal(select, first, index, "timestamp", &meta->timestamp);
  if (status.ok()) status = ReadReal(select, first + 1, index, "heading", &meta->heading_deg);
  if (status.ok()) status = ReadReal(select, first + 2, index, "altitude", &meta->altitude_m);
  if (status.ok()) status = ReadGreyLevel(select, first + 3, index, "mean_intensity", &meta->mean_intensity);
  if (status.ok()) status = ReadGreyLevel(select, first + 4, index, "ground_intensity", &meta->ground_intensity);
  if (!status.ok()) return status;
  const std::optional<double> ground =
      version >= kGroundIntensitySchema ? std::optional(meta->ground_intensity) : std::nullopt;
  const RouteChecksum actual = internal::ChecksumKeyframeFields(index, meta->timestamp, meta->heading_deg,
                                                                meta->altitude_m, meta->mean_intensity, ground);
  return VerifyChecksum(version >= kChecksumSchema, select, first + 5, actual,
                        "keyframe " + std::to_string(index) + "'s telemetry");
}

// The header checksum (schema 4) over every setting read from the file.
Status VerifyHeader(const std::map<std::string, std::string>& entries) {
  auto it = entries.find(kHeaderChecksumKey);
  if (it == entries.end()) return Status::CorruptData(std::string("the route header: no checksum") + kDamaged);
  const std::string expected = std::to_string(internal::ChecksumHeader(entries, kHeaderChecksumKey));
  if (it->second != expected) return Status::CorruptData(std::string("the route header: checksum mismatch") + kDamaged);
  return Status::Ok();
}

}  // namespace

struct RouteReader::Impl {
  SqliteDatabase db;
  RouteInfo info;
  int keyframes = 0;
  int version = 0;

  bool checksummed() const { return version >= kChecksumSchema; }
  Status CheckIndex(int index) const;
  // Keyframe `index`'s blob `column` (features, thumbnail) and its checksum,
  // stepped to its row and checked.
  Status SelectBlob(int index, const char* column, RoutePart part, SqliteStatement* select) const;
  Status DecodeChecked(int index, std::span<const std::uint8_t> blob, FeatureSet* features) const;
};

RouteReader::RouteReader() : impl_(std::make_unique<Impl>()) {}
RouteReader::~RouteReader() = default;
RouteReader::RouteReader(RouteReader&&) noexcept = default;
RouteReader& RouteReader::operator=(RouteReader&&) noexcept = default;
const RouteInfo& RouteReader::info() const { return impl_->info; }
int RouteReader::keyframes() const { return impl_->keyframes; }
int RouteReader::schema_version() const { return impl_->version; }
bool RouteReader::checksummed() const { return impl_->checksummed(); }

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
    return Status::CorruptData(path +
                               " is empty: not a route (a teach that ended before its first keyframe "
                               "leaves such a file)");
  }
  Status status = impl_->db.Open(path, SQLITE_OPEN_READWRITE);
  if (!status.ok()) status = impl_->db.Open(path, SQLITE_OPEN_READONLY);
  if (!status.ok()) return status;
  std::int64_t application_id = 0, version = 0;
  status = internal::PragmaInt(impl_->db, "application_id", &application_id);
  if (!status.ok()) {
    return Status::CorruptData(path + " is not a retrace route: " + status.message());
  }
  if (application_id != kRouteApplicationId) {
    return Status::CorruptData(path + " is an SQLite file of another application, not a retrace route");
  }
  status = internal::PragmaInt(impl_->db, "user_version", &version);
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
  if (impl_->checksummed()) {
    status = VerifyHeader(entries);
    if (!status.ok()) return status.WithContext(path);
  }
  status = internal::MetaToInfo(entries, &impl_->info);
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

Status RouteReader::Impl::SelectBlob(int index, const char* column, RoutePart part, SqliteStatement* select) const {
  Status status = CheckIndex(index);
  if (!status.ok()) return status;
  const std::string sum = checksummed() ? std::string(column) + "_checksum" : "NULL";
  status = select->Prepare(db, "SELECT " + sum + ", " + column + " FROM keyframes WHERE idx = ?");
  if (!status.ok()) return status;
  select->Bind(1, static_cast<std::int64_t>(index));
  if (select->Step() != SQLITE_ROW) return db.Error("cannot read keyframe " + std::to_string(index));
  return VerifyChecksum(checksummed(), *select, 0, internal::ChecksumBytes(part, index, select->ColumnBlob(1)),
                        "keyframe " + std::to_string(index) + "'s " + column);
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
  Status status = impl_->SelectBlob(index, "features", RoutePart::kFeatures, &select);
  if (!status.ok()) return status;
  status = impl_->DecodeChecked(index, select.ColumnBlob(1), features);
  if (!status.ok()) *features = FeatureSet{};  // never half a keyframe
  return status;
}

Status RouteReader::Read(int index, KeyframeRecord* keyframe) const {
  *keyframe = KeyframeRecord{};
  Status status = impl_->CheckIndex(index);
  if (!status.ok()) return status;
  KeyframeRecord record;
  SqliteStatement select;
  status = select.Prepare(impl_->db,
                          std::string("SELECT ") + FieldColumns(impl_->version) + " FROM keyframes WHERE idx = ?");
  if (!status.ok()) return status;
  select.Bind(1, static_cast<std::int64_t>(index));
  if (select.Step() != SQLITE_ROW) return impl_->db.Error("cannot read keyframe " + std::to_string(index));
  KeyframeMeta fields;
  status = ReadFields(select, 0, index, impl_->version, &fields);
  if (!status.ok()) return status;
  record.index = index;
  record.timestamp = fields.timestamp;
  record.heading_deg = fields.heading_deg;
  record.altitude_m = fields.altitude_m;
  record.mean_intensity = fields.mean_intensity;
  record.ground_intensity = fields.ground_intensity;
  status = ReadFeatures(index, &record.features);
  if (status.ok()) status = ReadThumbnail(index, &record.thumbnail_jpeg);
  if (status.ok()) status = ReadHeadingCue(index, &record.heading_cue);
  if (status.code() == StatusCode::kNotFound) status = Status::Ok();  // no cue stored
  if (status.ok()) *keyframe = std::move(record);                     // never half a keyframe
  return status;
}

Status RouteReader::ReadAllMeta(std::vector<KeyframeMeta>* meta) const {
  meta->clear();
  if (!impl_->db.is_open()) return Status::FailedPrecondition("route: Open() was not called (or it failed)");
  SqliteStatement select;
  Status status = select.Prepare(
      impl_->db, std::string("SELECT idx, ") + FieldColumns(impl_->version) + " FROM keyframes ORDER BY idx");
  if (!status.ok()) return status;
  std::vector<KeyframeMeta> read;
  read.reserve(static_cast<std::size_t>(impl_->keyframes));
  int rc;
  while ((rc = select.Step()) == SQLITE_ROW) {
    const int index = static_cast<int>(select.ColumnInt(0));
    if (index != static_cast<int>(read.size())) {
      return Status::CorruptData("keyframe numbers have gaps at " + std::to_string(read.size()));
    }
    KeyframeMeta m;
    status = ReadFields(select, 1, index, impl_->version, &m);
    if (!status.ok()) return status;
    read.push_back(m);
  }
  if (rc != SQLITE_DONE) return impl_->db.Error("cannot read the keyframes' metadata");
  if (static_cast<int>(read.size()) != impl_->keyframes) {
    return Status::CorruptData("the route changed while it was read (" + std::to_string(read.size()) + " of " +
                               std::to_string(impl_->keyframes) + " keyframes)");
  }
  *meta = std::move(read);
  return Status::Ok();
}

Status RouteReader::ReadThumbnail(int index, std::vector<std::uint8_t>* jpeg) const {
  jpeg->clear();
  SqliteStatement select;
  Status status = impl_->SelectBlob(index, "thumbnail", RoutePart::kThumbnail, &select);
  if (!status.ok()) return status;
  const auto blob = select.ColumnBlob(1);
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
  status = select.Prepare(impl_->db, impl_->checksummed() ? "SELECT checksum, cue FROM keyframe_cues WHERE idx = ?"
                                                          : "SELECT NULL, cue FROM keyframe_cues WHERE idx = ?");
  if (!status.ok()) return Status::CorruptData("the heading cue table is unreadable (" + status.message() + ")");
  select.Bind(1, static_cast<std::int64_t>(index));
  const int rc = select.Step();
  if (rc == SQLITE_DONE) return Status::NotFound("keyframe " + std::to_string(index) + " has no heading cue");
  if (rc != SQLITE_ROW) return impl_->db.Error("cannot read keyframe " + std::to_string(index) + "'s heading cue");
  const auto blob = select.ColumnBlob(1);
  status = VerifyChecksum(impl_->checksummed(), select, 0, internal::ChecksumBytes(RoutePart::kHeadingCue, index, blob),
                          "keyframe " + std::to_string(index) + "'s heading cue");
  if (!status.ok()) return status;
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
  const Status status = CueTableInteger(impl_->db, impl_->version, impl_->keyframes,
                                        "SELECT COUNT(*) FROM keyframe_cues WHERE idx >= 0 AND idx < ?",
                                        "cannot count the heading cues", &value);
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
  Status status =
      select.Prepare(impl_->db, impl_->checksummed() ? "SELECT keyframes, options, vocabulary, words, checksum "
                                                       "FROM keyframe_index WHERE id = 0"
                                                     : "SELECT keyframes, options, vocabulary, words, NULL "
                                                       "FROM keyframe_index WHERE id = 0");
  if (!status.ok()) return Status::CorruptData("the keyframe index table is unreadable (" + status.message() + ")");
  const int rc = select.Step();
  if (rc == SQLITE_DONE) return Status::NotFound("the route stores no keyframe index (its teach did not finish)");
  if (rc != SQLITE_ROW) return impl_->db.Error("cannot read the keyframe index");
  const std::int64_t keyframes = select.ColumnInt(0);
  if (keyframes != impl_->keyframes) {
    return Status::CorruptData("the stored keyframe index covers " + std::to_string(keyframes) +
                               " keyframes but the route has " + std::to_string(impl_->keyframes));
  }
  const std::string options = select.ColumnText(1);
  status = VerifyChecksum(impl_->checksummed(), select, 4,
                          internal::ChecksumIndex(keyframes, options, select.ColumnBlob(2), select.ColumnBlob(3)),
                          "the stored keyframe index");
  if (!status.ok()) return status;
  status = internal::DecodeIndexOptions(options, &index->options);
  if (status.ok()) status = internal::DecodeVocabulary(select.ColumnBlob(2), &index->vocabulary);
  if (status.ok())
    status = internal::DecodeKeyframeWords(select.ColumnBlob(3), impl_->keyframes, &index->keyframe_words);
  if (!status.ok()) *index = KeyframeIndexData{};
  return status;
}

namespace {

// SQLite's own check of the file's pages and indexes (sqlite.org/pragma.html
// #pragma_integrity_check): "ok", or up to `limit` lines of what is wrong.
Status CheckPages(const SqliteDatabase& db, int limit, std::vector<std::string>* problems) {
  SqliteStatement check;
  Status status = check.Prepare(db, "PRAGMA integrity_check(" + std::to_string(limit) + ")");
  if (!status.ok()) return status;
  int rc;
  while ((rc = check.Step()) == SQLITE_ROW) {
    const std::string line = check.ColumnText(0);
    if (line != "ok") problems->push_back("file structure: " + line);
  }
  if (rc != SQLITE_DONE) problems->push_back("file structure: " + db.Error("integrity check").message());
  return Status::Ok();
}

}  // namespace

Status RouteReader::Verify(RouteVerification* report) const {
  *report = RouteVerification{};
  if (!impl_->db.is_open()) return Status::FailedPrecondition("route: Open() was not called (or it failed)");
  report->schema_version = impl_->version;
  report->checksummed = impl_->checksummed();
  report->keyframes = impl_->keyframes;
  Status status = CheckPages(impl_->db, 20, &report->problems);
  if (!status.ok()) return status;
  // Read checks every part of a keyframe; the first damaged part names it.
  for (int k = 0; k < impl_->keyframes; ++k) {
    KeyframeRecord record;
    status = Read(k, &record);
    if (!status.ok()) {
      report->problems.push_back(status.message());
      continue;
    }
    if (!record.heading_cue.empty()) ++report->heading_cues;
  }
  KeyframeIndexData index;
  status = ReadIndex(&index);
  report->index_stored = status.ok();
  if (!status.ok() && status.code() != StatusCode::kNotFound) report->problems.push_back(status.message());
  return Status::Ok();
}

}  // namespace retrace
