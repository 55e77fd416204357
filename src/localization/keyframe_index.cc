#include "retrace/localization/keyframe_index.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numeric>
#include <random>
#include <span>
#include <string>

#include "retrace/matching/hamming_matcher.h"

namespace retrace {
namespace {

// Bitwise majority of the members of a cluster: the binary "mean" that
// minimises the summed Hamming distance.
Descriptor Majority(const std::vector<int>& votes, int members) {
  Descriptor word{};
  for (int bit = 0; bit < kBriefBytes * 8; ++bit) {
    if (2 * votes[bit] > members) word[bit / 8] |= static_cast<std::uint8_t>(0x80u >> (bit % 8));
  }
  return word;
}

}  // namespace

Status KeyframeIndexOptions::Check() const {
  if (vocabulary_size < 2 || vocabulary_size > 1 << 16) {
    return Status::InvalidArgument("keyframe index: vocabulary_size must be in [2, 65536], got " +
                                   std::to_string(vocabulary_size));
  }
  if (training_descriptors < vocabulary_size) {
    return Status::InvalidArgument("keyframe index: training_descriptors must be at least vocabulary_size");
  }
  if (training_iterations < 1) {
    return Status::InvalidArgument("keyframe index: training_iterations must be >= 1");
  }
  return Status::Ok();
}

struct KeyframeIndex::Impl {
  struct Posting {
    int keyframe;
    float weight;
  };
  KeyframeIndexOptions options;
  std::vector<Descriptor> vocabulary;
  std::vector<std::vector<std::uint16_t>> keyframe_words;  // sorted word ids per keyframe, for Export
  HammingMatcher words;                                    // the vocabulary, packed for assignment
  std::vector<float> idf;
  std::vector<std::vector<Posting>> postings;  // word -> keyframes holding it
  int keyframe_count = 0;
  int word_count = 0;

  // L1-normalised tf-idf bag from sorted word ids, as (word, weight).
  void BagOfWords(const std::vector<int>& sorted_words, std::vector<std::pair<int, float>>* bag) const {
    bag->clear();
    double total = 0;
    for (std::size_t i = 0; i < sorted_words.size();) {
      std::size_t j = i;
      while (j < sorted_words.size() && sorted_words[j] == sorted_words[i]) ++j;
      const float weight = static_cast<float>(j - i) * idf[sorted_words[i]];
      if (weight > 0) {
        bag->emplace_back(sorted_words[i], weight);
        total += weight;
      }
      i = j;
    }
    if (total > 0) {
      for (auto& [word, weight] : *bag) weight = static_cast<float>(weight / total);
    }
  }
  // The sorted word ids of a set of descriptors.
  void Words(std::span<const Descriptor> descriptors, std::vector<int>* sorted_words) const {
    std::vector<BestTwoMatch> nearest;
    words.MatchBestTwo(descriptors, &nearest);
    sorted_words->resize(nearest.size());
    for (std::size_t i = 0; i < nearest.size(); ++i) (*sorted_words)[i] = nearest[i].best_train;
    std::sort(sorted_words->begin(), sorted_words->end());
  }
};

KeyframeIndex::KeyframeIndex() : impl_(std::make_unique<Impl>()) {}
KeyframeIndex::~KeyframeIndex() = default;
KeyframeIndex::KeyframeIndex(KeyframeIndex&&) noexcept = default;
KeyframeIndex& KeyframeIndex::operator=(KeyframeIndex&&) noexcept = default;

bool KeyframeIndex::built() const { return impl_->keyframe_count > 0; }
int KeyframeIndex::keyframes() const { return impl_->keyframe_count; }
int KeyframeIndex::vocabulary_size() const { return impl_->word_count; }

Status KeyframeIndex::Build(const KeyframeSet& keyframes, const KeyframeIndexOptions& options) {
  *impl_ = Impl{};
  Status status = options.Check();
  if (!status.ok()) return status;
  if (keyframes.empty()) {
    return Status::FailedPrecondition("keyframe index: the route has no features to index (no keyframes)");
  }

  // Sample training descriptors uniformly from the whole route in one pass
  // (reservoir sampling), a keyframe at a time: a route read on demand is
  // never all in memory, and neither is a list of all its features.
  std::mt19937_64 random(options.seed);
  std::vector<Descriptor> sample;
  sample.reserve(static_cast<std::size_t>(options.training_descriptors));
  std::size_t seen = 0;
  for (int k = 0; k < keyframes.size(); ++k) {
    const int one[] = {k};
    status = keyframes.Fetch(one);
    if (!status.ok()) return status.WithContext("keyframe index");
    const HammingMatcher& features = keyframes.matcher(k);
    for (int j = 0; j < features.train_size(); ++j, ++seen) {
      if (sample.size() < static_cast<std::size_t>(options.training_descriptors)) {
        sample.push_back(features.train_descriptor(j));
      } else if (const std::size_t slot = std::uniform_int_distribution<std::size_t>(0, seen)(random);
                 slot < sample.size()) {
        sample[slot] = features.train_descriptor(j);
      }
    }
  }
  if (sample.empty()) return Status::FailedPrecondition("keyframe index: the route has no features to index");
  const std::size_t sample_size = sample.size();
  const int word_count = static_cast<int>(std::min<std::size_t>(options.vocabulary_size, sample_size));

  // k-majority: k-means with Hamming distance and bitwise-majority centres.
  // Members are grouped by word so that one word's bit votes are counted at
  // a time (all words' votes at once would be 8 MB at 8192 words).
  std::vector<Descriptor> centres(sample.begin(), sample.begin() + word_count);
  std::vector<BestTwoMatch> nearest;
  std::vector<int> by_word(sample_size);
  std::vector<int> votes(kBriefBytes * 8);
  for (int iteration = 0; iteration < options.training_iterations; ++iteration) {
    HammingMatcher(centres).MatchBestTwo(sample, &nearest);
    std::iota(by_word.begin(), by_word.end(), 0);
    std::stable_sort(by_word.begin(), by_word.end(),
                     [&](int a, int b) { return nearest[a].best_train < nearest[b].best_train; });
    std::uniform_int_distribution<std::size_t> pick(0, sample_size - 1);
    std::size_t i = 0;
    for (int w = 0; w < word_count; ++w) {
      std::fill(votes.begin(), votes.end(), 0);
      int members = 0;
      for (; i < sample_size && nearest[by_word[i]].best_train == w; ++i, ++members) {
        const Descriptor& d = sample[by_word[i]];
        for (int byte = 0; byte < kBriefBytes; ++byte) {
          for (int bit = 0; bit < 8; ++bit) votes[byte * 8 + bit] += (d[byte] >> (7 - bit)) & 1;
        }
      }
      // An empty cluster restarts from a random sample so no word is wasted.
      centres[w] = members > 0 ? Majority(votes, members) : sample[pick(random)];
    }
  }
  // Every keyframe's words, with the vocabulary just learnt.
  impl_->words.SetTrain(centres);
  std::vector<std::vector<std::uint16_t>> keyframe_words(keyframes.size());
  std::vector<int> words;
  for (int k = 0; k < keyframes.size(); ++k) {
    const int one[] = {k};
    status = keyframes.Fetch(one);
    if (!status.ok()) return status.WithContext("keyframe index");
    if (keyframes.matcher(k).train_size() == 0) continue;
    impl_->Words(keyframes.descriptors(k), &words);
    keyframe_words[k].assign(words.begin(), words.end());
  }
  KeyframeIndexData data{options, std::move(centres), std::move(keyframe_words)};
  status = Restore(data);
  if (!status.ok()) return status;
  impl_->keyframe_words = std::move(data.keyframe_words);  // for Export: a built index is stored next
  return Status::Ok();
}

Status KeyframeIndex::Export(KeyframeIndexData* data) const {
  if (!built() || impl_->keyframe_words.empty()) {
    return Status::FailedPrecondition("keyframe index: only an index Build() made can be exported");
  }
  *data = {impl_->options, impl_->vocabulary, impl_->keyframe_words};
  return Status::Ok();
}

Status KeyframeIndex::Restore(const KeyframeIndexData& data) {
  *impl_ = Impl{};
  const int word_count = static_cast<int>(data.vocabulary.size());
  const int keyframe_count = static_cast<int>(data.keyframe_words.size());
  if (word_count < 1 || word_count > 1 << 16) {
    return Status::CorruptData("keyframe index: " + std::to_string(word_count) + " words (1-65536 expected)");
  }
  if (keyframe_count < 1) return Status::CorruptData("keyframe index: no keyframes");
  for (int k = 0; k < keyframe_count; ++k) {
    const std::vector<std::uint16_t>& list = data.keyframe_words[k];
    if (!std::is_sorted(list.begin(), list.end()) || (!list.empty() && list.back() >= word_count)) {
      return Status::CorruptData("keyframe index: keyframe " + std::to_string(k) +
                                 "'s words are unsorted or outside the vocabulary");
    }
  }
  Impl& impl = *impl_;
  impl.words.SetTrain(data.vocabulary);
  impl.word_count = word_count;
  impl.keyframe_count = keyframe_count;
  // idf = log(N / n_w), n_w = keyframes holding word w.
  std::vector<int> holders(word_count, 0);
  for (const std::vector<std::uint16_t>& list : data.keyframe_words) {
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (i == 0 || list[i] != list[i - 1]) ++holders[list[i]];
    }
  }
  impl.idf.assign(word_count, 0.0f);
  for (int w = 0; w < word_count; ++w) {
    impl.idf[w] =
        holders[w] > 0 ? static_cast<float>(std::log(static_cast<double>(keyframe_count) / holders[w])) : 0.0f;
  }
  impl.postings.assign(word_count, {});
  std::vector<int> sorted;
  std::vector<std::pair<int, float>> bag;
  for (int k = 0; k < keyframe_count; ++k) {
    sorted.assign(data.keyframe_words[k].begin(), data.keyframe_words[k].end());
    impl.BagOfWords(sorted, &bag);
    for (const auto& [word, weight] : bag) impl.postings[word].push_back({k, weight});
  }
  impl.options = data.options;
  impl.vocabulary = data.vocabulary;
  return Status::Ok();
}

const KeyframeIndexOptions& KeyframeIndex::options() const { return impl_->options; }

Status KeyframeIndex::Score(const FeatureSet& current, std::vector<double>* scores) const {
  if (!built()) return Status::FailedPrecondition("keyframe index: Build() was not called");
  scores->assign(impl_->keyframe_count, 0.0);
  std::vector<int> words;
  impl_->Words(current.descriptors, &words);
  std::vector<std::pair<int, float>> bag;
  impl_->BagOfWords(words, &bag);
  for (const auto& [word, weight] : bag) {
    for (const Impl::Posting& p : impl_->postings[word]) {
      (*scores)[p.keyframe] += std::min(weight, p.weight);
    }
  }
  return Status::Ok();
}

Status KeyframeIndex::CandidateSegments(const FeatureSet& current, int count, std::vector<int>* segments) const {
  segments->clear();
  std::vector<double> scores;
  Status status = Score(current, &scores);
  if (!status.ok()) return status;
  const int segment_count = impl_->keyframe_count - 1;
  if (segment_count < 1) return Status::FailedPrecondition("keyframe index: route has no segment");
  std::vector<int> order(segment_count);
  std::iota(order.begin(), order.end(), 0);
  auto segment_score = [&](int s) { return scores[s] + scores[s + 1]; };
  const int kept = std::clamp(count, 1, segment_count);
  std::partial_sort(order.begin(), order.begin() + kept, order.end(), [&](int a, int b) {
    const double sa = segment_score(a), sb = segment_score(b);
    return sa != sb ? sa > sb : a < b;
  });
  segments->assign(order.begin(), order.begin() + kept);
  return Status::Ok();
}

}  // namespace retrace
