#pragma once

// A synthetic forward-looking camera among 3D landmarks, with ground truth:
// what the localization and control tests reason about. Each landmark has
// one random BRIEF descriptor; every view flips a few of its bits (noise)
// and adds clutter features that match nothing. Keypoint size follows the
// pinhole model (size ~ focal x radius / depth), so flying forward makes
// features grow exactly as the seed paper's Algorithm 2 assumes. Like real
// BRIEF, descriptors are not scale invariant: a landmark seen at another
// scale than its canonical 20 px has bits_per_octave bits per octave of
// scale change flipped (the same bits for the same scale), so views from
// nearby positions match better than views from far along the route.

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "retrace/features/feature_extractor.h"

namespace retrace::testing {

// Camera frame: x right, y down, z forward (optical axis). World frame: the
// same axes at yaw 0. Yaw turns the camera towards +x (right), radians.
struct CameraPose {
  double x = 0, y = 0, z = 0;
  double yaw = 0;
};

struct PinholeCamera {
  int width = 640;
  int height = 480;
  double focal = 320;  // pixels: about 90 degrees horizontal field of view
};

struct Landmark {
  double x, y, z;
  double radius;                             // metres; sets the feature size
  Descriptor descriptor;                     // as seen at the canonical size
  std::array<std::uint8_t, 256> flip_order;  // which bits scale change flips first
};

struct SyntheticScene {
  PinholeCamera camera;
  std::vector<Landmark> landmarks;
};

// `count` landmarks in a corridor ahead of the origin: x in [-half_width,
// half_width], y in [-half_height, half_height], z in [near, far].
SyntheticScene MakeCorridorScene(int count, double half_width, double half_height, double near, double far,
                                 std::uint64_t seed);

struct SyntheticView {
  FeatureSet features;
  std::vector<int> landmark_of;  // per keypoint; -1 for clutter
};

struct ViewNoise {
  int flipped_bits = 12;  // per descriptor, of 256
  double bits_per_octave = 40;
  int clutter = 100;  // random features that match nothing
  double pixel_sigma = 0.3;
};

// Projects the scene into the camera at `pose`. Landmarks behind the camera,
// outside the image (with BRIEF's border margin) or too small to detect are
// not seen.
SyntheticView RenderView(const SyntheticScene& scene, const CameraPose& pose, const ViewNoise& noise,
                         std::mt19937_64& random);

// Where a landmark projects at `pose`; false when it is behind the camera.
bool Project(const PinholeCamera& camera, const CameraPose& pose, double x, double y, double z, double* u, double* v,
             double* depth);

}  // namespace retrace::testing
