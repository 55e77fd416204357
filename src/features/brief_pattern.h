#pragma once

#include <array>
#include <cstdint>

#include "retrace/features/brief.h"

namespace retrace::internal {

using retrace::BriefTest;
using retrace::kBriefPatternRadius;
using retrace::kBriefTests;

// The fixed test pattern (tools/generate_brief_pattern.py).
extern const std::array<BriefTest, kBriefTests> kBriefPattern;

}  // namespace retrace::internal
