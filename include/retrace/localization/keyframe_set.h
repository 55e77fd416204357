#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/matching/hamming_matcher.h"

namespace retrace {

// Reads keyframe k's features (keypoints and descriptors) for a KeyframeSet
// that keeps its keyframes on disk until they are needed.
using KeyframeLoader = std::function<Status(int keyframe, FeatureSet* features)>;

// The reference keyframes of a route, ready for matching: keyframe k's
// features, its descriptors packed for the matcher once (not every frame),
// and a small grey thumbnail for the difference rate D (Eq. 11). n + 1
// keyframes make n segments; segment s lies between keyframes s and s + 1
// (the paper numbers both from 1; retrace from 0).
//
// To halve the memory of long routes the descriptors are kept only in the
// matcher's packed form: features(k).descriptors is empty once the
// keyframe is in the set, and descriptors(k) unpacks a copy when one is
// needed (index building).
//
// Two ways to fill it:
//  - Add() keeps every keyframe in memory (evaluation, tests, short routes);
//  - Load() keeps at most `cache_keyframes` in memory and reads the others
//    through a loader when they are needed. Repeating only ever looks at a
//    window of 3-4 keyframes, or at the dozen a global localization checks,
//    so a 1000-keyframe route (~60 MB of features) repeats in the memory of
//    a few keyframes (docs/teach_repeat.md, memory).
// Not thread-safe, not even its const methods: reading a keyframe that is
// not in memory loads it.
class KeyframeSet {
 public:
  KeyframeSet();
  ~KeyframeSet();
  KeyframeSet(KeyframeSet&&) noexcept;
  KeyframeSet& operator=(KeyframeSet&&) noexcept;

  // Appends a keyframe. `thumbnail` may be empty when D is not needed.
  // Every keyframe must come from images of the same size.
  Status Add(FeatureSet features, cv::Mat thumbnail = {});

  // Makes this a set of `count` keyframes of image_width x image_height
  // images read on demand through `loader`, at most cache_keyframes (>= 4)
  // of them in memory at a time (more while Fetch() holds more). These
  // keyframes have no thumbnails.
  Status Load(int count, int image_width, int image_height, KeyframeLoader loader, int cache_keyframes);
  bool on_demand() const { return static_cast<bool>(loader_); }
  // Keyframes whose features are in memory now.
  int resident() const { return on_demand() ? static_cast<int>(in_memory_.size()) : size(); }

  // Brings these keyframes into memory and keeps them there until the next
  // Fetch(): what a localization call does before it matches, so that a
  // keyframe that cannot be read is reported as an error, not matched as
  // an empty one. A no-op for a set filled by Add().
  Status Fetch(std::span<const int> keyframes) const;

  int size() const { return static_cast<int>(keyframes_.size()); }
  int segment_count() const { return size() > 1 ? size() - 1 : 0; }
  bool empty() const { return keyframes_.empty(); }

  // Keypoints and image size of keyframe k (descriptors: see above). For an
  // on-demand set a keyframe not in memory is loaded first (one that cannot
  // be read reads as no features: call Fetch() to learn why); the
  // reference stays valid while fewer than cache_keyframes other keyframes
  // are loaded, and for keyframes held by Fetch() until the next Fetch().
  const FeatureSet& features(int k) const { return Get(k).features; }
  std::vector<Descriptor> descriptors(int k) const;
  const HammingMatcher& matcher(int k) const { return Get(k).matcher; }
  const cv::Mat& thumbnail(int k) const { return Get(k).thumbnail; }
  int image_width() const { return image_width_; }
  int image_height() const { return image_height_; }

 private:
  struct Entry {
    FeatureSet features;
    HammingMatcher matcher;
    cv::Mat thumbnail;
  };
  static Entry MakeEntry(FeatureSet features, cv::Mat thumbnail);
  const Entry& Get(int k) const;
  Status LoadOne(int k) const;
  void Touch(int k) const;
  void Evict(int keep) const;

  mutable std::vector<std::unique_ptr<Entry>> keyframes_;  // null: on disk
  int image_width_ = 0;
  int image_height_ = 0;
  KeyframeLoader loader_;
  int cache_keyframes_ = 0;
  // On-demand sets: which keyframes are in memory, when each was last
  // used (a tick count, for least-recently-used eviction), what Fetch()
  // holds.
  mutable std::vector<int> in_memory_;
  mutable std::vector<std::uint64_t> last_used_;
  mutable std::uint64_t tick_ = 0;
  mutable std::vector<char> held_;
  mutable std::vector<int> held_list_;
};

}  // namespace retrace
