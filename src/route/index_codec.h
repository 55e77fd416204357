#pragma once

// The byte layout of a route's stored keyframe index (KeyframeIndexData):
//   options: text "vocabulary_size training_descriptors training_iterations seed"
//   vocabulary: words x 32 bytes (BRIEF-32 descriptors)
//   words: per keyframe { u32 count | count x u16 word id }, little-endian
// Every length and id is checked on decode: a forged cache gives
// CorruptData, never a crash, an out-of-bounds read or a huge allocation.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "retrace/core/status.h"
#include "retrace/localization/keyframe_index.h"

namespace retrace::internal {

std::string EncodeIndexOptions(const KeyframeIndexOptions& options);
Status DecodeIndexOptions(const std::string& text, KeyframeIndexOptions* options);

void EncodeVocabulary(const std::vector<Descriptor>& vocabulary, std::vector<std::uint8_t>* bytes);
Status DecodeVocabulary(std::span<const std::uint8_t> bytes, std::vector<Descriptor>* vocabulary);

void EncodeKeyframeWords(const std::vector<std::vector<std::uint16_t>>& words, std::vector<std::uint8_t>* bytes);
// `keyframes` lists are expected.
Status DecodeKeyframeWords(std::span<const std::uint8_t> bytes, int keyframes,
                           std::vector<std::vector<std::uint16_t>>* words);

}  // namespace retrace::internal
