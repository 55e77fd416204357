#include "src/route/route_schema.h"

#include <cmath>
#include <memory>
#include <sstream>

#include "retrace/core/image.h"

namespace retrace::internal {
namespace {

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
  auto nibble = [](char c) { return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1; };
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

}  // namespace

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
  for (auto [key, value] : {std::pair{"image_width", &width},
                            {"image_height", &height},
                            {"detector.hessian_threshold", &threshold},
                            {"detector.octaves", &octaves},
                            {"detector.layers_per_octave", &layers},
                            {"detector.initial_sampling_step", &step},
                            {"detector.upright", &upright},
                            {"detector.max_keypoints", &cap},
                            {"descriptor.bytes", &bytes},
                            {"descriptor.patch_size", &patch},
                            {"descriptor.kernel_size", &kernel},
                            {"descriptor.steered", &steered}}) {
    Status status = number(key, value);
    if (!status.ok()) return status;
    // Every setting but the threshold becomes an int: a crafted 1e10
    // would wrap (or be undefined) in the cast.
    if (value != &threshold && (*value < -1e9 || *value > 1e9 || *value != std::floor(*value))) {
      return Status::CorruptData(std::string("route setting '") + key +
                                 "' is not a whole number of a sane size: " + meta.at(key));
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

Status PragmaInt(const SqliteDatabase& db, const std::string& pragma, std::int64_t* value) {
  SqliteStatement statement;
  Status status = statement.Prepare(db, "PRAGMA " + pragma);
  if (!status.ok()) return status;
  if (statement.Step() != SQLITE_ROW) return db.Error("cannot read " + pragma);
  *value = statement.ColumnInt(0);
  return Status::Ok();
}

}  // namespace retrace::internal
