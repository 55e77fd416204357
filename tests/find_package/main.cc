// A downstream program: proves find_package(retrace) and retrace::retrace work
// from an installed tree, not just inside this build.
#include <retrace/features/feature_extractor.h>
#include <retrace/matching/hamming_matcher.h>
#include <cstdio>
int main() {
  cv::Mat image(200, 200, CV_8UC1, cv::Scalar(0));
  for (int i = 0; i < 10; ++i) image(cv::Rect(20 + 15 * i, 40 + 10 * (i % 3), 8, 8)).setTo(255);
  retrace::FeatureExtractor extractor;
  retrace::FeatureSet f;
  auto stats = extractor.Extract(image, &f);
  std::vector<retrace::BestTwoMatch> m;
  retrace::HammingMatcher(f.descriptors).MatchBestTwo(f.descriptors, &m);
  std::printf("%s %zu keypoints, target %s\n", stats.status.ToString().c_str(), f.size(), retrace::MatcherSimdTarget());
}
