#include "src/route/index_codec.h"

#include <cstring>
#include <sstream>

namespace retrace::internal {

std::string EncodeIndexOptions(const KeyframeIndexOptions& o) {
  return std::to_string(o.vocabulary_size) + " " + std::to_string(o.training_descriptors) + " " +
         std::to_string(o.training_iterations) + " " + std::to_string(o.seed);
}

Status DecodeIndexOptions(const std::string& text, KeyframeIndexOptions* options) {
  std::istringstream in(text);
  KeyframeIndexOptions o;
  std::string rest;
  if (!(in >> o.vocabulary_size >> o.training_descriptors >> o.training_iterations >> o.seed) || (in >> rest)) {
    return Status::CorruptData("keyframe index: unreadable options '" + text.substr(0, 80) + "'");
  }
  Status status = o.Check();
  if (!status.ok()) return Status::CorruptData(status.message());
  *options = o;
  return Status::Ok();
}

void EncodeVocabulary(const std::vector<Descriptor>& vocabulary, std::vector<std::uint8_t>* bytes) {
  bytes->resize(vocabulary.size() * kBriefBytes);
  for (std::size_t w = 0; w < vocabulary.size(); ++w) {
    std::memcpy(bytes->data() + w * kBriefBytes, vocabulary[w].data(), kBriefBytes);
  }
}

Status DecodeVocabulary(std::span<const std::uint8_t> bytes, std::vector<Descriptor>* vocabulary) {
  vocabulary->clear();
  if (bytes.empty() || bytes.size() % kBriefBytes != 0 || bytes.size() / kBriefBytes > (1u << 16)) {
    return Status::CorruptData("keyframe index: a vocabulary of " + std::to_string(bytes.size()) +
                               " bytes is not 1-65536 words of 32 bytes");
  }
  vocabulary->resize(bytes.size() / kBriefBytes);
  for (std::size_t w = 0; w < vocabulary->size(); ++w) {
    std::memcpy((*vocabulary)[w].data(), bytes.data() + w * kBriefBytes, kBriefBytes);
  }
  return Status::Ok();
}

void EncodeKeyframeWords(const std::vector<std::vector<std::uint16_t>>& words, std::vector<std::uint8_t>* bytes) {
  bytes->clear();
  for (const std::vector<std::uint16_t>& list : words) {
    const auto count = static_cast<std::uint32_t>(list.size());
    for (int i = 0; i < 4; ++i) bytes->push_back(static_cast<std::uint8_t>(count >> (8 * i)));
    for (std::uint16_t id : list) {
      bytes->push_back(static_cast<std::uint8_t>(id & 0xFF));
      bytes->push_back(static_cast<std::uint8_t>(id >> 8));
    }
  }
}

Status DecodeKeyframeWords(std::span<const std::uint8_t> bytes, int keyframes,
                           std::vector<std::vector<std::uint16_t>>* words) {
  words->clear();
  // Each list takes at least its 4-byte count: a forged keyframe count
  // cannot make this reserve more than the blob could hold.
  if (keyframes < 0 || static_cast<std::size_t>(keyframes) > bytes.size() / 4) {
    return Status::CorruptData("keyframe index: " + std::to_string(bytes.size()) + " bytes cannot hold " +
                               std::to_string(keyframes) + " keyframes' words");
  }
  words->reserve(static_cast<std::size_t>(keyframes));
  std::size_t at = 0;
  for (int k = 0; k < keyframes; ++k) {
    if (bytes.size() - at < 4) return Status::CorruptData("keyframe index: words end at keyframe " + std::to_string(k));
    std::uint32_t count = 0;
    for (int i = 0; i < 4; ++i) count |= static_cast<std::uint32_t>(bytes[at + i]) << (8 * i);
    at += 4;
    if (count > (bytes.size() - at) / 2) {
      return Status::CorruptData("keyframe index: keyframe " + std::to_string(k) + " claims " + std::to_string(count) +
                                 " words past the end of the data");
    }
    std::vector<std::uint16_t> list(count);
    for (std::uint32_t i = 0; i < count; ++i, at += 2) {
      list[i] = static_cast<std::uint16_t>(bytes[at] | (bytes[at + 1] << 8));
    }
    words->push_back(std::move(list));
  }
  if (at != bytes.size()) return Status::CorruptData("keyframe index: bytes left after the last keyframe's words");
  return Status::Ok();
}

}  // namespace retrace::internal
