#include "retrace/localization/keyframe_set.h"

#include <string>

namespace retrace {

Status KeyframeSet::Add(FeatureSet features, cv::Mat thumbnail) {
  if (features.descriptors.size() != features.keypoints.size()) {
    return Status::InvalidArgument("keyframe " + std::to_string(size()) + " has " +
                                   std::to_string(features.keypoints.size()) + " keypoints but " +
                                   std::to_string(features.descriptors.size()) + " descriptors");
  }
  if (features.image_width <= 0 || features.image_height <= 0) {
    return Status::InvalidArgument("keyframe " + std::to_string(size()) +
                                   " does not say which image size it was detected on");
  }
  if (!keyframes_.empty() &&
      (features.image_width != image_width_ || features.image_height != image_height_)) {
    return Status::InvalidArgument(
        "keyframe " + std::to_string(size()) + " is " + std::to_string(features.image_width) +
        "x" + std::to_string(features.image_height) + " but the route's keyframes are " +
        std::to_string(image_width_) + "x" + std::to_string(image_height_));
  }
  image_width_ = features.image_width;
  image_height_ = features.image_height;
  Entry entry;
  entry.matcher.SetTrain(features.descriptors);
  features.descriptors.clear();
  features.descriptors.shrink_to_fit();
  entry.features = std::move(features);
  entry.thumbnail = std::move(thumbnail);
  keyframes_.push_back(std::move(entry));
  return Status::Ok();
}

std::vector<Descriptor> KeyframeSet::descriptors(int k) const {
  const HammingMatcher& matcher = keyframes_[k].matcher;
  std::vector<Descriptor> out(static_cast<std::size_t>(matcher.train_size()));
  for (int j = 0; j < matcher.train_size(); ++j) out[static_cast<std::size_t>(j)] = matcher.train_descriptor(j);
  return out;
}

}  // namespace retrace
