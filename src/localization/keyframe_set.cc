#include "retrace/localization/keyframe_set.h"

#include <string>

namespace retrace {
namespace {

Status CheckKeyframe(int k, const FeatureSet& features, int width, int height) {
  if (features.descriptors.size() != features.keypoints.size()) {
    return Status::InvalidArgument("keyframe " + std::to_string(k) + " has " +
                                   std::to_string(features.keypoints.size()) + " keypoints but " +
                                   std::to_string(features.descriptors.size()) + " descriptors");
  }
  if (features.image_width <= 0 || features.image_height <= 0) {
    return Status::InvalidArgument("keyframe " + std::to_string(k) +
                                   " does not say which image size it was detected on");
  }
  if (width > 0 && (features.image_width != width || features.image_height != height)) {
    return Status::InvalidArgument("keyframe " + std::to_string(k) + " is " + std::to_string(features.image_width) +
                                   "x" + std::to_string(features.image_height) + " but the route's keyframes are " +
                                   std::to_string(width) + "x" + std::to_string(height));
  }
  return Status::Ok();
}

}  // namespace

KeyframeSet::KeyframeSet() = default;
KeyframeSet::~KeyframeSet() = default;
KeyframeSet::KeyframeSet(KeyframeSet&&) noexcept = default;
KeyframeSet& KeyframeSet::operator=(KeyframeSet&&) noexcept = default;

KeyframeSet::Entry KeyframeSet::MakeEntry(FeatureSet features, cv::Mat thumbnail) {
  Entry entry;
  entry.matcher.SetTrain(features.descriptors);
  features.descriptors.clear();
  features.descriptors.shrink_to_fit();
  entry.features = std::move(features);
  entry.thumbnail = std::move(thumbnail);
  return entry;
}

Status KeyframeSet::Add(FeatureSet features, cv::Mat thumbnail) {
  if (on_demand()) return Status::FailedPrecondition("keyframes: Add() on a set that loads on demand");
  Status status = CheckKeyframe(size(), features, empty() ? 0 : image_width_, image_height_);
  if (!status.ok()) return status;
  image_width_ = features.image_width;
  image_height_ = features.image_height;
  keyframes_.push_back(std::make_unique<Entry>(MakeEntry(std::move(features), std::move(thumbnail))));
  return Status::Ok();
}

Status KeyframeSet::Load(int count, int image_width, int image_height, KeyframeLoader loader, int cache_keyframes) {
  if (count < 0 || image_width <= 0 || image_height <= 0 || !loader) {
    return Status::InvalidArgument("keyframes: Load() needs a count >= 0, an image size and a loader");
  }
  // A window of 3 segments touches 4 keyframes at once.
  if (cache_keyframes < 4) {
    return Status::InvalidArgument("keyframes: cache_keyframes must be >= 4, got " + std::to_string(cache_keyframes));
  }
  *this = KeyframeSet();
  keyframes_.resize(static_cast<std::size_t>(count));
  image_width_ = image_width;
  image_height_ = image_height;
  loader_ = std::move(loader);
  cache_keyframes_ = cache_keyframes;
  last_used_.assign(static_cast<std::size_t>(count), 0);
  held_.assign(static_cast<std::size_t>(count), 0);
  return Status::Ok();
}

void KeyframeSet::Touch(int k) const {
  if (on_demand()) last_used_[static_cast<std::size_t>(k)] = ++tick_;
}

void KeyframeSet::Evict(int keep) const {
  while (static_cast<int>(in_memory_.size()) > cache_keyframes_) {
    std::size_t oldest = in_memory_.size();
    for (std::size_t i = 0; i < in_memory_.size(); ++i) {
      const int k = in_memory_[i];
      if (k == keep || held_[static_cast<std::size_t>(k)]) continue;
      if (oldest == in_memory_.size() ||
          last_used_[static_cast<std::size_t>(k)] < last_used_[static_cast<std::size_t>(in_memory_[oldest])]) {
        oldest = i;
      }
    }
    if (oldest == in_memory_.size()) return;  // everything left is held
    keyframes_[static_cast<std::size_t>(in_memory_[oldest])].reset();
    in_memory_.erase(in_memory_.begin() + static_cast<std::ptrdiff_t>(oldest));
  }
}

Status KeyframeSet::LoadOne(int k) const {
  FeatureSet features;
  Status status = loader_(k, &features);
  if (!status.ok()) return status.WithContext("keyframe " + std::to_string(k));
  status = CheckKeyframe(k, features, image_width_, image_height_);
  if (!status.ok()) return status;
  keyframes_[static_cast<std::size_t>(k)] = std::make_unique<Entry>(MakeEntry(std::move(features), {}));
  in_memory_.push_back(k);
  Touch(k);
  Evict(k);
  return Status::Ok();
}

const KeyframeSet::Entry& KeyframeSet::Get(int k) const {
  const auto& entry = keyframes_[static_cast<std::size_t>(k)];
  if (entry) {
    Touch(k);
    return *entry;
  }
  if (LoadOne(k).ok()) return *keyframes_[static_cast<std::size_t>(k)];
  static const Entry kUnreadable;
  return kUnreadable;
}

Status KeyframeSet::Fetch(std::span<const int> keyframes) const {
  if (!on_demand()) return Status::Ok();
  for (int k : held_list_) held_[static_cast<std::size_t>(k)] = 0;
  held_list_.clear();
  for (int k : keyframes) {
    if (k < 0 || k >= size()) {
      return Status::InvalidArgument("keyframe " + std::to_string(k) + " is not in the route (0-" +
                                     std::to_string(size() - 1) + ")");
    }
    held_[static_cast<std::size_t>(k)] = 1;
    held_list_.push_back(k);
  }
  for (int k : keyframes) {
    if (keyframes_[static_cast<std::size_t>(k)]) {
      Touch(k);
      continue;
    }
    Status status = LoadOne(k);
    if (!status.ok()) return status;
  }
  return Status::Ok();
}

std::vector<Descriptor> KeyframeSet::descriptors(int k) const {
  const HammingMatcher& matcher = Get(k).matcher;
  std::vector<Descriptor> out(static_cast<std::size_t>(matcher.train_size()));
  for (int j = 0; j < matcher.train_size(); ++j) out[static_cast<std::size_t>(j)] = matcher.train_descriptor(j);
  return out;
}

}  // namespace retrace
