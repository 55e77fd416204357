#pragma once

// Heading registration between two photos of one place (Krajnik et al.,
// RAS 2017): match features, then vote for the horizontal shift of the
// scene. Used by `retrace eval heading` and the GRIEF pattern training.

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"
#include "retrace/features/feature_extractor.h"
#include "retrace/heading/image_shift.h"

namespace retrace {

// Features of one image in a form every matcher below takes.
struct Detected {
  std::vector<cv::Point2f> points;
  std::vector<int> sign;  // Laplacian sign (retrace only); empty = unknown
  cv::Mat descriptors;    // CV_8U rows of 32 bytes (binary) or CV_32F rows (SIFT)
};

Detected FromFeatureSet(const FeatureSet& features);

// How features are paired for the vote.
enum class HeadingMatching {
  kRatio,        // a -> b nearest neighbours passing the ratio test (the protocol's own, with its 0.95)
  kSymmetric,    // those, plus b -> a ones passing it in their own direction
  kMutual,       // cross-checked nearest neighbours, no ratio test
  kMutualRatio,  // cross-checked and passing the ratio test both ways
};
// "ratio", "symmetric", "mutual", "mutual-ratio".
const char* HeadingMatchingName(HeadingMatching matching);
// False (and *matching untouched) for a name that is none of those.
bool ParseHeadingMatching(std::string_view name, HeadingMatching* matching);

// What a match's vertical displacement is measured from before the
// vertical limit applies.
enum class VerticalCentre {
  kLevel,    // zero: the camera's height and pitch the same at both visits (the protocol)
  kDensest,  // the mean of the densest `window`-px band of the matches' vertical shifts
};

// "level", "densest".
const char* VerticalCentreName(VerticalCentre centre);

struct ShiftVoteOptions {
  HeadingMatching matching = HeadingMatching::kRatio;
  double ratio = 0.95;     // nearest < ratio x second-nearest
  bool same_sign = false;  // match only equal Laplacian signs (retrace features)
  // Histogram voting over horizontal displacement with the bins free to
  // slide: the `window`-pixel interval of dx holding the most matches (of
  // those whose vertical displacement stays below vertical_limit: the
  // camera's height barely changes between visits), and the mean dx in
  // it. This equals the protocol's 20-px histogram tried at every offset.
  double window = 20;
  double vertical_limit = 50;
  // The scene's vertical shift between visits is not zero: stromovka's
  // truth has |dy| up to 89 px (the robot's pitch on snow), so a limit
  // around level drops every right match of those pairs. Centred on the
  // densest band of dy, the feature votes keep them: on stromovka (where
  // it was chosen) the mean over 20 pattern draws fell from 21.8 to 20.0 %,
  // on planetarium-months (held out) from 4.7 to 3.5 % (docs/localization.md,
  // "Feature-only heading against the reference"). Fused with the
  // whole-image cue it lost a pair on stromovka; pass kLevel there.
  VerticalCentre vertical_centre = VerticalCentre::kDensest;
  // Then the median of the votes within `refine` pixels of that window's
  // mean (0 = the window's mean, the protocol as published). The truth is
  // the scene's median shift, and parallax spreads a scene's shifts over
  // more than 20 px (near trees shift more than the far edge of the
  // path): about half the wrong estimates were 35-45 px off, the window
  // sitting on one flank of the spread. 40 px brought 1600-feature errors
  // on stromovka from 19.8 % to 15.8 % (30 and 50 gave the same; chosen on
  // that set, so optimistic by a pair or two).
  double refine = 40;
  // Weight of the whole-image cue (image_shift.h) against the feature
  // votes; 0 = features only, the protocol. With a weight w, the shift is
  // the argmax over dx of votes(dx) / max votes + w * NCC(dx), votes(dx)
  // counting matches within window / 2 of dx, then refined as above.
  // Chosen on stromovka (see docs/localization.md): 6 with the default
  // cue (gradient orientations and sky), 3-4 with the intensity template.
  double image_weight = 0;
  // OK, or InvalidArgument naming the field out of range.
  Status Check() const;
};

// A BRIEF pattern ensemble: `first` and count - 1 random patterns, seeds
// seed_base + 1 ... seed_base + count - 1. Wrong matches depend on the
// pattern and right ones do not, so votes pooled over an ensemble's
// matchings (EstimateShiftFromVotes) outvote each pattern's own wrong
// clusters.
std::vector<BriefPattern> PatternEnsemble(const BriefPattern& first, int count, std::uint64_t seed_base);

// The committed ensemble's seed base: far above the seeds `eval heading
// --pattern-draws` uses, so the two never share a pattern.
inline constexpr std::uint64_t kEnsembleSeedBase = 1'000'000;

// Pairs (index in a, index in b) by the chosen scheme.
std::vector<std::pair<int, int>> MatchForHeading(const Detected& a, const Detected& b, const ShiftVoteOptions& options);

// The shift x_b - x_a of the scene, or NaN when nothing matched. `image`
// (the two images' ShiftCurve) is fused in when options.image_weight > 0.
double EstimateShift(const Detected& a, const Detected& b, const std::vector<std::pair<int, int>>& pairs,
                     const ShiftVoteOptions& options, const ShiftCurve* image = nullptr);

// Where the pairs' vertical displacements y_b - y_a are centred (0 for
// VerticalCentre::kLevel).
double VerticalShiftCentre(const Detected& a, const Detected& b, const std::vector<std::pair<int, int>>& pairs,
                           const ShiftVoteOptions& options);

// The horizontal displacements x_b - x_a of the pairs whose vertical one
// stays within options.vertical_limit of VerticalShiftCentre, appended to *dx:
// the votes.
void AppendVotes(const Detected& a, const Detected& b, const std::vector<std::pair<int, int>>& pairs,
                 const ShiftVoteOptions& options, std::vector<double>* dx);

// EstimateShift on votes pooled from several matchings of one pair of
// images (a pattern ensemble: the same keypoints described by several BRIEF
// patterns, each matched on its own). `dx` need not be sorted.
double EstimateShiftFromVotes(std::vector<double> dx, const ShiftVoteOptions& options,
                              const ShiftCurve* image = nullptr);

}  // namespace retrace
