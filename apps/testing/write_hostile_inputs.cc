// Writes the hostile inputs of issue 20 into a folder, for
// cli_hostile_test.cmake to hand to the CLI: image bombs (headers that
// declare gigapixels over a few bytes), a truncated JPEG, a folder whose
// images are a symlink loop or a folder, a route with no keyframes, and a
// route with one flipped bit in keyframe 1's features.
// Made at test time: nothing crafted is stored in the repository.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "retrace/core/jpeg.h"
#include "retrace/route/route_store.h"
#include "src/testing/test_data.h"

namespace {

namespace fs = std::filesystem;

bool Write(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

void PutBigEndian32(std::vector<std::uint8_t>* bytes, std::size_t at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) (*bytes)[at + i] = static_cast<std::uint8_t>(value >> (24 - 8 * i));
}

// A real 16x16 PNG whose IHDR then declares side x side.
std::vector<std::uint8_t> PngBomb(std::uint32_t side) {
  std::vector<std::uint8_t> png;
  cv::imencode(".png", cv::Mat(16, 16, CV_8UC1, cv::Scalar(9)), png);
  PutBigEndian32(&png, 16, side);
  PutBigEndian32(&png, 20, side);
  return png;
}

// A real 16x16 JPEG whose SOF0 then declares 60000 x 60000.
std::vector<std::uint8_t> JpegBomb() {
  std::vector<std::uint8_t> jpeg;
  retrace::EncodeJpeg(cv::Mat(16, 16, CV_8UC1, cv::Scalar(9)), 90, &jpeg);
  for (std::size_t i = 0; i + 8 < jpeg.size(); ++i) {
    if (jpeg[i] == 0xFF && jpeg[i + 1] == 0xC0) {
      jpeg[i + 5] = jpeg[i + 7] = 0xEA;
      jpeg[i + 6] = jpeg[i + 8] = 0x60;
      break;
    }
  }
  return jpeg;
}

retrace::FeatureSet SomeFeatures(int seed) {
  retrace::FeatureSet features;
  features.image_width = 640;
  features.image_height = 480;
  for (int i = 0; i < 50; ++i) {
    retrace::Keypoint k;
    k.x = static_cast<float>(20 + (i * 37 + seed * 11) % 600);
    k.y = static_cast<float>(20 + (i * 53 + seed * 7) % 440);
    k.size = 20;
    k.response = 1000;
    retrace::Descriptor d;
    std::uint32_t state = 12345u + 7919u * static_cast<std::uint32_t>(seed) + 104729u * static_cast<std::uint32_t>(i);
    for (auto& byte : d) {  // a linear congruential stream: no two descriptors alike
      state = state * 1664525u + 1013904223u;
      byte = static_cast<std::uint8_t>(state >> 24);
    }
    features.keypoints.push_back(k);
    features.descriptors.push_back(d);
  }
  return features;
}

// A two-keyframe route, then one bit of keyframe 1's 10th descriptor
// flipped in the file: what a bad sector or a bit flip on an SD card does.
bool WriteDamagedRoute(const fs::path& path, const retrace::RouteInfo& info) {
  retrace::RouteWriter writer;
  if (!writer.Create(path.string(), info).ok()) return false;
  for (int k = 0; k < 2; ++k) {
    retrace::KeyframeRecord keyframe;
    keyframe.timestamp = k;
    keyframe.features = SomeFeatures(k);
    if (!writer.Append(keyframe).ok()) return false;
  }
  if (!writer.Close().ok()) return false;
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const retrace::Descriptor target = SomeFeatures(1).descriptors[10];
  auto at = std::search(bytes.begin(), bytes.end(), target.begin(), target.end());
  if (at == bytes.end()) return false;
  at[3] ^= 0x10;
  return Write(path, bytes);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_hostile_inputs DIR\n");
    return 2;
  }
  const fs::path dir = argv[1];
  std::error_code error;
  fs::remove_all(dir, error);
  fs::create_directories(dir / "loop");
  fs::create_directories(dir / "folder-frame" / "frame0.jpg");
  bool ok = Write(dir / "bomb.png", PngBomb(60000)) && Write(dir / "big.png", PngBomb(30000)) &&
            Write(dir / "bomb.jpg", JpegBomb());
  std::vector<std::uint8_t> jpeg;
  ok = ok && retrace::EncodeJpeg(retrace::testing::BlurredNoise(640, 480, 1, 3), 90, &jpeg).ok();
  jpeg.resize(jpeg.size() / 2);
  ok = ok && Write(dir / "truncated.jpg", jpeg);
  fs::create_symlink("b.jpg", dir / "loop" / "a.jpg", error);
  fs::create_symlink("a.jpg", dir / "loop" / "b.jpg", error);
  ok = ok && !error;
  retrace::RouteInfo info;
  info.image_width = 640;
  info.image_height = 480;
  retrace::RouteWriter writer;
  ok = ok && writer.Create((dir / "empty.route").string(), info).ok() && writer.Close().ok();
  ok = ok && WriteDamagedRoute(dir / "damaged.route", info);
  if (!ok) {
    std::fprintf(stderr, "write_hostile_inputs: could not write %s\n", dir.c_str());
    return 1;
  }
  return 0;
}
