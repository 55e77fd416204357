#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/localization/keyframe_set.h"

namespace retrace {

// Beyond the seed paper: global localization over a long route cannot
// match the current image against every keyframe (about 0.5 ms each), so
// retrace first ranks keyframes with a bag of binary words and verifies only
// the best few segments with the paper's methods. This is the retrieval
// step of DBoW2 (Galvez-Lopez and Tardos 2012) with a flat vocabulary:
// words from k-majority clustering of the route's own BRIEF descriptors,
// tf-idf weights, and the L1 score (1 - |v - w|_1 / 2 = sum of minima).
struct KeyframeIndexOptions {
  // Words in the vocabulary. More words make rarer, more telling words and
  // shorter posting lists, but every query descriptor is compared with
  // every word: 8192 costs ~1.5 ms per 1000-feature query and, on the
  // gardens-point walk, ranks the true segment in the top 3 far more often
  // than 1024 (docs/localization.md).
  int vocabulary_size = 8192;
  // Descriptors sampled from the route to learn the words.
  int training_descriptors = 100000;
  int training_iterations = 8;
  std::uint64_t seed = 20160527;
  Status Check() const;
  bool operator==(const KeyframeIndexOptions&) const = default;
};

// What an index is made of, to store with the route so that a repeat starts
// without training the vocabulary again (1.8 s at 100 keyframes, 20 s at
// 10 000): the options it was trained with, the words, and each keyframe's
// descriptors as word ids (sorted). idf weights and posting lists follow
// from these in one counting pass.
struct KeyframeIndexData {
  KeyframeIndexOptions options;
  std::vector<Descriptor> vocabulary;
  std::vector<std::vector<std::uint16_t>> keyframe_words;  // one list per keyframe
};

struct KeyframeScore {
  int keyframe = -1;
  double score = 0;  // in [0, 1]; 1 = the same bag of words
};

class KeyframeIndex {
 public:
  KeyframeIndex();
  ~KeyframeIndex();
  KeyframeIndex(KeyframeIndex&&) noexcept;
  KeyframeIndex& operator=(KeyframeIndex&&) noexcept;

  // Learns the vocabulary from the route and indexes every keyframe.
  Status Build(const KeyframeSet& keyframes, const KeyframeIndexOptions& options = {});
  // The index Build() made, as data to store; an index restored from it
  // scores exactly as the one built. (A restored index keeps no per-keyframe
  // words, 2 bytes a feature, so it cannot be exported again.)
  Status Export(KeyframeIndexData* data) const;
  // An index from stored data, checked (every word id within the
  // vocabulary, at least one keyframe): a corrupt cache is refused, never
  // trusted.
  Status Restore(const KeyframeIndexData& data);

  bool built() const;
  const KeyframeIndexOptions& options() const;
  int keyframes() const;
  int vocabulary_size() const;

  // Similarity of `current` to every keyframe, keyframe order.
  Status Score(const FeatureSet& current, std::vector<double>* scores) const;

  // The `count` segments whose two keyframes together look most like
  // `current` (score of keyframe s + score of keyframe s + 1), best first.
  Status CandidateSegments(const FeatureSet& current, int count, std::vector<int>* segments) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace
