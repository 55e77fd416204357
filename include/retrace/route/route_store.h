#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/keyframe_index.h"

namespace retrace {

// What a whole route records once (the seed paper's Section 7: features,
// heading and altitude are enough to repeat it).
struct RouteInfo {
  int image_width = 0;  // camera resolution at teach time
  int image_height = 0;
  // The detector and descriptor options every keyframe was made with,
  // the BRIEF pattern included: repeat rebuilds its extractor from these.
  FeatureExtractorOptions extractor;
  std::string created;  // ISO 8601, UTC; filled by RouteWriter::Create
  std::string retrace_version;
  // Free-form: pilot, vehicle, place, weather ...
  std::map<std::string, std::string> metadata;
};

// One taught keyframe.
struct KeyframeRecord {
  int index = -1;                            // 0-based, in teach order
  double timestamp = 0;                      // seconds, the teach clock
  double heading_deg = 0;                    // magnetometer, compass degrees
  double altitude_m = 0;                     // altimeter
  FeatureSet features;                       // keypoints (x, y, size, response, octave, sign, angle) + BRIEF
  std::vector<std::uint8_t> thumbnail_jpeg;  // small, for inspection; may be empty
  // Mean grey level of the keyframe as stored (its thumbnail's, else the
  // frame's), for exposure compensation in repeat; 0 = unknown.
  double mean_intensity = 0;
  // The same of its lower half (GroundIntensity in core/image.h), where a
  // forward camera sees the ground: what ExposureRegion::kGround matches
  // (schema 5); 0 = unknown.
  double ground_intensity = 0;
  // What the whole-image heading cue needs of the keyframe (EncodeImageCue,
  // heading/heading_cue.h), committed with it; empty = none (schema 3).
  std::vector<std::uint8_t> heading_cue;
};

// A keyframe without its features: what a repeat needs of every keyframe
// at start-up, read for the whole route in one query.
struct KeyframeMeta {
  double timestamp = 0;         // seconds, the teach clock
  double heading_deg = 0;       // magnetometer, compass degrees
  double altitude_m = 0;        // altimeter
  double mean_intensity = 0;    // see KeyframeRecord; 0 = unknown
  double ground_intensity = 0;  // see KeyframeRecord; 0 = unknown
};

// Why a route cannot be repeated with these options: which setting differs
// (descriptor pattern, smoothing, steering, detector layout, resolution).
// The hessian threshold and the keypoint cap may differ: they change how
// many features are found, not what a feature means.
Status CheckRouteCompatible(const RouteInfo& route, const FeatureExtractorOptions& options, int image_width,
                            int image_height);

// Writes a route: one SQLite file, WAL journal, one transaction per
// keyframe with synchronous=FULL, so that a process killed at any point
// (kill -9, power loss) leaves every keyframe committed before it readable.
// Not thread-safe.
class RouteWriter {
 public:
  RouteWriter();
  ~RouteWriter();
  RouteWriter(RouteWriter&&) noexcept;
  RouteWriter& operator=(RouteWriter&&) noexcept;

  // Takes `path` for this writer before the route's first keyframe (a teach
  // learns the camera size from its first frame): an exclusive lock, so a
  // second writer fails at once, naming the process that holds it. An
  // existing file is never overwritten unless `overwrite`, and then only
  // if it is a route; it is replaced only when Create() runs. The lock is
  // held until Close(); a reserved file never created is removed again.
  Status Reserve(const std::string& path, bool overwrite = false);
  // Creates `path` (reserving it first unless Reserve() did). An existing
  // file is never overwritten unless `overwrite`: it may hold a recorded
  // flight.
  Status Create(const std::string& path, const RouteInfo& info, bool overwrite = false);
  // Validates and commits one keyframe; on failure (disk full, bad data)
  // nothing of it is written and earlier keyframes are untouched.
  Status Append(const KeyframeRecord& keyframe);
  int keyframes() const;
  // Stores the route's keyframe index (built from the keyframes committed
  // so far), replacing an earlier one, so that repeat need not train it.
  Status WriteIndex(const KeyframeIndexData& index);
  // Checkpoints the WAL into the main file, closes it and releases the lock.
  Status Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// What RouteReader::Verify found, record by record.
struct RouteVerification {
  int schema_version = 0;
  // Schema 4 and later: every record carries a checksum, so damage is found.
  // An older route is read whole, which finds only what fails to decode.
  bool checksummed = false;
  int keyframes = 0;
  bool index_stored = false;
  int heading_cues = 0;
  // One line per damaged part, naming its keyframe; empty = the route is whole.
  std::vector<std::string> problems;
  bool whole() const { return problems.empty(); }
};

// Reads a route written by RouteWriter (also one a killed teach left).
// From schema 4 every part read is checked against its checksum, and a
// part that does not match is CorruptData naming its keyframe.
class RouteReader {
 public:
  RouteReader();
  ~RouteReader();
  RouteReader(RouteReader&&) noexcept;
  RouteReader& operator=(RouteReader&&) noexcept;

  // Opens and validates the header: a missing file, a file that is not
  // SQLite, an SQLite file of another application, and a route from a newer
  // retrace each get their own message.
  Status Open(const std::string& path);
  const RouteInfo& info() const;
  int keyframes() const;
  int schema_version() const;  // 1: no brightness column, no stored index
  bool checksummed() const;    // schema >= 4: every record carries a checksum
  // Every keyframe's metadata in one query (mean_intensity 0 in a schema-1
  // route: it has none; ReadThumbnail gives what to compute it from).
  Status ReadAllMeta(std::vector<KeyframeMeta>* meta) const;
  Status ReadThumbnail(int index, std::vector<std::uint8_t>* jpeg) const;
  // The stored keyframe index: NotFound when the route has none (schema 1,
  // or a teach killed before it finished), CorruptData when it does not
  // decode or does not cover every keyframe.
  Status ReadIndex(KeyframeIndexData* index) const;
  // Keyframe `index`'s stored heading cue (bytes of EncodeImageCue):
  // NotFound when the route has none for it (schema < 3, or taught with
  // TeachOptions::store_heading_cue off).
  Status ReadHeadingCue(int index, std::vector<std::uint8_t>* cue) const;
  // Keyframes with a stored heading cue (0 before schema 3); reads the
  // whole cue table.
  Status CountHeadingCues(int* count) const;
  // Whether any keyframe has a stored heading cue, without the scan.
  Status HasHeadingCues(bool* any) const;
  // Reads keyframe `index` (0 ... keyframes() - 1), its heading cue
  // included; a corrupt record is reported, not trusted.
  Status Read(int index, KeyframeRecord* keyframe) const;
  // Only keyframe `index`'s features: what a route repeated on demand reads
  // when localization needs a keyframe.
  Status ReadFeatures(int index, FeatureSet* features) const;
  // Reads all of the route: SQLite's own integrity check of the file, then
  // every keyframe (telemetry, features, thumbnail, heading cue) and the
  // keyframe index, each checked. Damage goes to `report`; the Status is
  // an error only when the route cannot be read at all.
  Status Verify(RouteVerification* report) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Stores `index` in an existing route file (a route taught before indexes
// were stored, found at its first repeat), upgrading a schema-1 file in the
// same transaction: the brightness column (`mean_intensity`, one per
// keyframe) is added and the schema becomes 2. Nothing changes on failure.
Status CacheRouteIndex(const std::string& path, const KeyframeIndexData& index,
                       const std::vector<double>& mean_intensity);

// The schema version this retrace writes; it reads 1 to 5. 2 added each
// keyframe's mean_intensity and the keyframe_index table, 3 the
// keyframe_cues table (one heading cue per keyframe), 4 a checksum on every
// record and on the header (src/route/record_checksum.h), 5 each
// keyframe's ground_intensity.
inline constexpr int kRouteSchemaVersion = 5;

// The widest and tallest image a route stores features of: keypoint
// positions are kept in 1/16 px in 16 bits. A teach of a larger camera is
// scaled down to fit at its first frame (Navigator), and its repeats are
// scaled to the route's size like any other camera mode.
inline constexpr int kMaxRouteImageSide = 4095;

}  // namespace retrace
