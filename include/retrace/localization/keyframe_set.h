#pragma once

#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace {

// The reference keyframes of a route, ready for matching: keyframe k's
// features, its descriptors packed for the matcher once (not every frame),
// and a small grey thumbnail for the difference rate D (Eq. 11). n + 1
// keyframes make n segments; segment s lies between keyframes s and s + 1
// (the paper numbers both from 1; retrace from 0).
//
// To halve the memory of long routes the descriptors are kept only in the
// matcher's packed form: features(k).descriptors is empty after Add, and
// descriptors(k) unpacks a copy when one is needed (index building).
class KeyframeSet {
 public:
  // Appends a keyframe. `thumbnail` may be empty when D is not needed.
  // Every keyframe must come from images of the same size.
  Status Add(FeatureSet features, cv::Mat thumbnail = {});

  int size() const { return static_cast<int>(keyframes_.size()); }
  int segment_count() const { return size() > 1 ? size() - 1 : 0; }
  bool empty() const { return keyframes_.empty(); }

  // Keypoints and image size of keyframe k (descriptors: see above).
  const FeatureSet& features(int k) const { return keyframes_[k].features; }
  std::vector<Descriptor> descriptors(int k) const;
  const HammingMatcher& matcher(int k) const { return keyframes_[k].matcher; }
  const cv::Mat& thumbnail(int k) const { return keyframes_[k].thumbnail; }
  int image_width() const { return image_width_; }
  int image_height() const { return image_height_; }

 private:
  struct Entry {
    FeatureSet features;
    HammingMatcher matcher;
    cv::Mat thumbnail;
  };
  std::vector<Entry> keyframes_;
  int image_width_ = 0;
  int image_height_ = 0;
};

}  // namespace retrace
