// libFuzzer target for everything that reads a route file: the keyframe
// feature codec (fed the bytes directly) and the whole reader (the bytes
// written to a file and opened as a route, every keyframe read). Bad bytes
// must give a Status, never a crash, a hang or an out-of-bounds read.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>

#include "retrace/route/route_store.h"
#include "src/route/feature_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  // First byte chooses the target, so one corpus covers both.
  const std::span<const std::uint8_t> bytes(data + 1, size - 1);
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
    }
  }
  return 0;
}
