#pragma once

// What the route file's writer and reader share: the file's identity, the
// schema versions, and the header settings that rebuild a RouteInfo.

#include <cstdint>
#include <map>
#include <string>

#include "retrace/core/status.h"
#include "retrace/route/route_store.h"
#include "src/route/sqlite.h"

namespace retrace::internal {

// 'RTRC' as SQLite's application_id: marks an SQLite file as a retrace route.
inline constexpr std::int64_t kRouteApplicationId = 0x52545243;

// The first schema whose records carry checksums (record_checksum.h).
inline constexpr int kChecksumSchema = 4;

// The first schema storing each keyframe's ground_intensity.
inline constexpr int kGroundIntensitySchema = 5;

// The route header's own checksum, stored among its settings (schema 4).
inline constexpr const char* kHeaderChecksumKey = "checksum.header";

// The route header's settings, one text value per key.
std::map<std::string, std::string> InfoToMeta(const RouteInfo& info);
// The settings back, each checked against sane bounds: a crafted header
// is CorruptData, never a gigapixel camera or a wrapped integer.
Status MetaToInfo(const std::map<std::string, std::string>& meta, RouteInfo* info);

Status PragmaInt(const SqliteDatabase& db, const std::string& pragma, std::int64_t* value);

}  // namespace retrace::internal
