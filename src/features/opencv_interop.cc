#include "retrace/features/opencv_interop.h"

#include <cstring>

namespace retrace {

std::vector<cv::KeyPoint> ToCvKeyPoints(std::span<const Keypoint> keypoints) {
  std::vector<cv::KeyPoint> out;
  out.reserve(keypoints.size());
  for (const Keypoint& k : keypoints) out.emplace_back(k.x, k.y, k.size, k.angle, k.response, k.octave, k.laplacian);
  return out;
}

cv::Mat DescriptorsToMat(std::span<const Descriptor> descriptors) {
  cv::Mat m(static_cast<int>(descriptors.size()), kBriefBytes, CV_8UC1);
  for (std::size_t i = 0; i < descriptors.size(); ++i) {
    std::memcpy(m.ptr(static_cast<int>(i)), descriptors[i].data(), kBriefBytes);
  }
  return m;
}

}  // namespace retrace
