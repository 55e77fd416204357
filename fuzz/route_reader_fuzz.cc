// libFuzzer target for the image-header reader (every decoder path checks
// a declared size with it first), the CLI's telemetry CSV reader, and for
// everything that reads a route
// file: the keyframe
// feature codec, the stored index's word lists and the heading cue codec
// (fed the bytes directly), and the whole reader (the bytes written to a file and opened
// as a route: every keyframe, the metadata query, the stored index, which
// is then restored). Bad bytes must give a Status, never a crash, a hang or
// an out-of-bounds read.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "apps/retrace/telemetry_csv.h"
#include "retrace/core/image_header.h"
#include "retrace/core/jpeg.h"
#include "retrace/heading/heading_cue.h"
#include "retrace/route/route_store.h"
#include "src/route/feature_codec.h"
#include "src/route/index_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  // First byte chooses the target, so one corpus covers all four.
  const std::span<const std::uint8_t> bytes(data + 1, size - 1);
  if (data[0] % 8 == 2) {
    retrace::ImageCue cue;
    if (retrace::DecodeImageCue(bytes, retrace::ImageShiftOptions{}, &cue).ok()) {
      retrace::ShiftCurve curve;
      (void)retrace::CompareImageCues(cue, cue, retrace::ImageShiftOptions{}, &curve);
    }
    return 0;
  }
  if (data[0] % 8 == 4) {
    retrace::ImageHeader header;
    if (retrace::ReadImageHeader(bytes.data(), bytes.size(), &header).ok() &&
        (header.width <= 0 || header.height <= 0)) {
      __builtin_trap();
    }
    // A JPEG within a small limit is decoded too: the limit must hold.
    cv::Mat image;
    if (retrace::DecodeJpeg(bytes, &image, true, 1 << 20).ok() && image.total() > (1u << 20)) __builtin_trap();
    return 0;
  }
  if (data[0] % 8 == 6) {
    std::vector<retrace::cli::TelemetryRow> rows;
    const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    if (retrace::cli::ParseTelemetryCsv(text, "fuzz.csv", &rows).ok()) {
      for (const retrace::cli::TelemetryRow& row : rows) {
        const double h = row.telemetry.heading_deg;
        if (!std::isnan(h) && !(h >= 0 && h < 360)) __builtin_trap();
      }
    }
    return 0;
  }
  if (data[0] % 4 == 3) {
    std::vector<std::vector<std::uint16_t>> words;
    (void)retrace::internal::DecodeKeyframeWords(bytes, data[0] >> 2, &words);
    return 0;
  }
  if (data[0] & 1) {
    retrace::FeatureSet features;
    const retrace::Status status = retrace::internal::DecodeFeatures(bytes, &features);
    if (status.ok() && features.descriptors.size() != features.keypoints.size()) __builtin_trap();
    return 0;
  }
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("retrace-fuzz-" + std::to_string(getpid()) + ".route")).string();
  for (const std::string& file : {path, path + "-wal", path + "-shm"}) std::remove(file.c_str());
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
  retrace::RouteReader reader;
  if (reader.Open(path).ok()) {
    for (int k = 0; k < reader.keyframes() && k < 64; ++k) {
      retrace::KeyframeRecord keyframe;
      (void)reader.Read(k, &keyframe);
      retrace::ImageCue cue;
      if (!keyframe.heading_cue.empty()) (void)retrace::DecodeImageCue(keyframe.heading_cue, {}, &cue);
    }
    std::vector<retrace::KeyframeMeta> meta;
    (void)reader.ReadAllMeta(&meta);
    retrace::KeyframeIndexData stored;
    if (reader.ReadIndex(&stored).ok()) {
      retrace::KeyframeIndex index;
      (void)index.Restore(stored);
    }
  }
  return 0;
}
