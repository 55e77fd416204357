#include "src/testing/synthetic_route.h"

#include <algorithm>
#include <cmath>

namespace retrace::testing {
namespace {

Descriptor RandomDescriptor(std::mt19937_64& random) {
  Descriptor d;
  for (auto& byte : d) byte = static_cast<std::uint8_t>(random());
  return d;
}

}  // namespace

SyntheticScene MakeCorridorScene(int count, double half_width, double half_height, double near, double far,
                                 std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> x(-half_width, half_width);
  std::uniform_real_distribution<double> y(-half_height, half_height);
  std::uniform_real_distribution<double> z(near, far);
  std::uniform_real_distribution<double> radius(0.1, 0.4);
  SyntheticScene scene;
  for (int i = 0; i < count; ++i) {
    Landmark l{x(random), y(random), z(random), radius(random), RandomDescriptor(random), {}};
    for (int b = 0; b < 256; ++b) l.flip_order[b] = static_cast<std::uint8_t>(b);
    std::shuffle(l.flip_order.begin(), l.flip_order.end(), random);
    scene.landmarks.push_back(l);
  }
  return scene;
}

bool Project(const PinholeCamera& camera, const CameraPose& pose, double x, double y, double z, double* u, double* v,
             double* depth) {
  const double dx = x - pose.x, dy = y - pose.y, dz = z - pose.z;
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  const double xc = c * dx - s * dz;
  const double zc = s * dx + c * dz;
  if (zc <= 0.1) return false;
  // Pixel centres at integers, so the optical axis hits (w - 1) / 2.
  *u = (camera.width - 1) / 2.0 + camera.focal * xc / zc;
  *v = (camera.height - 1) / 2.0 + camera.focal * dy / zc;
  *depth = zc;
  return true;
}

SyntheticView RenderView(const SyntheticScene& scene, const CameraPose& pose, const ViewNoise& noise,
                         std::mt19937_64& random) {
  SyntheticView view;
  const PinholeCamera& camera = scene.camera;
  view.features.image_width = camera.width;
  view.features.image_height = camera.height;
  std::normal_distribution<double> pixel(0, noise.pixel_sigma);
  std::uniform_int_distribution<int> bit(0, kBriefBytes * 8 - 1);
  constexpr double kMargin = 28;  // BRIEF drops points nearer the border
  auto inside = [&](double u, double v) {
    return u >= kMargin && v >= kMargin && u < camera.width - kMargin && v < camera.height - kMargin;
  };
  for (int i = 0; i < static_cast<int>(scene.landmarks.size()); ++i) {
    const Landmark& l = scene.landmarks[i];
    double u, v, depth;
    if (!Project(camera, pose, l.x, l.y, l.z, &u, &v, &depth)) continue;
    u += pixel(random);
    v += pixel(random);
    const double size = 2 * camera.focal * l.radius / depth;
    if (!inside(u, v) || size < 9 || size > 400) continue;
    Keypoint k;
    k.x = static_cast<float>(u);
    k.y = static_cast<float>(v);
    k.size = static_cast<float>(size);
    k.response = static_cast<float>(1000.0 / depth);
    k.laplacian = 1;
    Descriptor d = l.descriptor;
    auto flip = [&d](int b) { d[b / 8] ^= static_cast<std::uint8_t>(0x80u >> (b % 8)); };
    const double octaves = std::log2(size / 20.0);
    const int scale_flips = std::min(128, static_cast<int>(std::lround(noise.bits_per_octave * std::abs(octaves))));
    const int first = octaves >= 0 ? 0 : 128;  // growing and shrinking flip different bits
    for (int f = 0; f < scale_flips; ++f) flip(l.flip_order[first + f]);
    for (int f = 0; f < noise.flipped_bits; ++f) {
      flip(bit(random));
    }
    view.features.keypoints.push_back(k);
    view.features.descriptors.push_back(d);
    view.landmark_of.push_back(i);
  }
  std::uniform_real_distribution<double> u(kMargin, camera.width - kMargin);
  std::uniform_real_distribution<double> v(kMargin, camera.height - kMargin);
  std::uniform_real_distribution<double> size(9, 60);
  for (int c = 0; c < noise.clutter; ++c) {
    Keypoint k;
    k.x = static_cast<float>(u(random));
    k.y = static_cast<float>(v(random));
    k.size = static_cast<float>(size(random));
    k.response = 10;
    k.laplacian = -1;
    view.features.keypoints.push_back(k);
    view.features.descriptors.push_back(RandomDescriptor(random));
    view.landmark_of.push_back(-1);
  }
  return view;
}

}  // namespace retrace::testing
