#include "retrace/sim/verdict.h"

#include <cmath>
#include <cstdio>

namespace retrace::sim {
namespace {

double Horizontal2(const Vec3& a, const Vec3& b) { return (a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y); }

// How far the vehicle moves between two looks at the taught path: small
// against max_skipped_m, large against the distance flown in one frame, so
// that a long flight costs a few thousand looks, and hovering none.
constexpr double kPassStepM = 0.25;

}  // namespace

Status CompletionCriteria::Check() const {
  if (!(abandon_beyond_m >= corridor_m)) {
    return Status::InvalidArgument("simulator: abandon_beyond_m must be at least the corridor");
  }
  for (double v : {end_radius_m, end_height_m, corridor_m, abandon_beyond_m, give_up_hovering_s}) {
    if (!(v > 0 && v < 1000)) {
      return Status::InvalidArgument(
          "simulator: completion radii, corridor and give-up time must be in (0, 1000) (m, s)");
    }
  }
  if (!(max_skipped_m >= 0 && max_skipped_m < 1000)) {
    return Status::InvalidArgument("simulator: max_skipped_m must be in [0, 1000) m");
  }
  return Status::Ok();
}

TaughtPathCoverage::TaughtPathCoverage(const std::vector<Vec3>& taught, double radius_m, std::size_t from)
    : taught_(taught), passed_(taught.size(), false), radius_m_(radius_m), from_(from) {
  along_m_.reserve(taught_.size());
  double along = 0;
  for (std::size_t i = 0; i < taught_.size(); ++i) {
    if (i > 0) along += std::sqrt(Horizontal2(taught_[i], taught_[i - 1]));
    along_m_.push_back(along);
  }
}

void TaughtPathCoverage::Pass(const Vec3& position) {
  if (last_look_ && Horizontal2(position, *last_look_) < kPassStepM * kPassStepM) return;
  last_look_ = position;
  const double r2 = radius_m_ * radius_m_;
  for (std::size_t i = from_; i < taught_.size(); ++i) {
    if (!passed_[i] && Horizontal2(taught_[i], position) <= r2) passed_[i] = true;
  }
}

TaughtPathCoverage::Gap TaughtPathCoverage::Skipped() const {
  Gap longest;
  if (from_ >= taught_.size()) return longest;
  // The start is owed: a vehicle set down off the route that joins it
  // further on went by what lies between.
  std::size_t last_passed = from_;
  for (std::size_t i = from_ + 1; i < taught_.size(); ++i) {
    if (!passed_[i]) continue;
    const double length = along_m_[i] - along_m_[last_passed];
    if (i > last_passed + 1 && length > longest.length_m)
      longest = {length, along_m_[last_passed], along_m_[i], last_passed, i};
    last_passed = i;
  }
  return longest;
}

FlightVerdict JudgeFlight(const CompletionCriteria& criteria, const FlightRecord& flight) {
  FlightVerdict verdict;
  verdict.finished = flight.finished;
  verdict.end_error_m = std::sqrt(Horizontal2(flight.stopped_at, flight.taught_end));
  verdict.end_height_error_m = flight.stopped_at.z - flight.taught_end.z;
  const bool at_end =
      verdict.end_error_m <= criteria.end_radius_m && std::abs(verdict.end_height_error_m) <= criteria.end_height_m;
  verdict.false_finish = flight.finished && !at_end;
  verdict.left_corridor = flight.max_cross_track_m > criteria.corridor_m;
  // Only a flight that reached the end is judged on what it went by: one
  // stopped short has failed anyway, and later parts of the route that
  // pass near where it flew would count as gone by.
  if (at_end) verdict.skipped = flight.skipped;
  verdict.shortcut = verdict.skipped.length_m > criteria.max_skipped_m;
  char why[200] = "";
  if (!flight.finished) {
    std::snprintf(why, sizeof why, "never reached the end (stopped %.2f m from it)", verdict.end_error_m);
  } else if (verdict.false_finish) {
    std::snprintf(why, sizeof why, "FALSE FINISH: the engine said finished %.2f m (%+.2f m in height) from the end",
                  verdict.end_error_m, verdict.end_height_error_m);
  } else if (verdict.left_corridor) {
    std::snprintf(why, sizeof why, "left the %.1f m corridor (%.2f m off the taught path)", criteria.corridor_m,
                  flight.max_cross_track_m);
  } else if (verdict.shortcut) {
    std::snprintf(why, sizeof why,
                  "SHORTCUT: went by %.1f m of the route (%.0f-%.0f m along it) without coming within %.1f m",
                  flight.skipped.length_m, flight.skipped.from_m, flight.skipped.to_m, criteria.corridor_m);
  }
  verdict.why = why;
  verdict.completed = verdict.why.empty();
  return verdict;
}

}  // namespace retrace::sim
