#include "retrace/sim/verdict.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace retrace::sim {
namespace {

FlightRecord At(const Vec3& stopped_at, double max_cross_track_m, bool finished = true) {
  return {.finished = finished,
          .stopped_at = stopped_at,
          .taught_end = {10, 5, 2},
          .max_cross_track_m = max_cross_track_m,
          .skipped = {}};
}

// Issue 18's honest end, without a flight: where the vehicle stopped and how
// far it strayed decide, not what the engine said.
TEST(FlightVerdict, CompletedOnlyAtTheEndAndInsideTheCorridor) {
  const CompletionCriteria criteria;
  FlightVerdict v = JudgeFlight(criteria, At({10.6, 5.5, 2.3}, 1.2));
  EXPECT_TRUE(v.completed) << v.why;
  EXPECT_NEAR(v.end_error_m, std::hypot(0.6, 0.5), 1e-12);
  EXPECT_NEAR(v.end_height_error_m, 0.3, 1e-12);

  v = JudgeFlight(criteria, At({8.5, 5, 2}, 0.4));  // "finished" 1.5 m short
  EXPECT_FALSE(v.completed);
  EXPECT_TRUE(v.false_finish);
  EXPECT_NE(v.why.find("FALSE FINISH"), std::string::npos) << v.why;
  v = JudgeFlight(criteria, At({10, 5, 2.6}, 0.4));  // at the end, 0.6 m too high
  EXPECT_TRUE(v.false_finish);
  v = JudgeFlight(criteria, At({10, 5, 2}, 0.4, false));
  EXPECT_FALSE(v.completed);
  EXPECT_FALSE(v.false_finish);
  EXPECT_NE(v.why.find("never reached"), std::string::npos) << v.why;
  v = JudgeFlight(criteria, At({10, 5, 2}, 3.2));  // at the end, but it cut a corner by 3.2 m
  EXPECT_FALSE(v.completed);
  EXPECT_TRUE(v.left_corridor);
  EXPECT_FALSE(v.false_finish);
}

TEST(FlightVerdict, AShortcutFailsAFlightThatStayedInTheCorridor) {
  const CompletionCriteria criteria;
  FlightRecord flight = At({10, 5, 2}, 0.5);
  flight.skipped = {.length_m = 1.5, .from_m = 20, .to_m = 21.5};
  EXPECT_TRUE(JudgeFlight(criteria, flight).completed) << "within max_skipped_m";
  flight.skipped = {.length_m = 28, .from_m = 80, .to_m = 108};
  const FlightVerdict v = JudgeFlight(criteria, flight);
  EXPECT_FALSE(v.completed);
  EXPECT_TRUE(v.shortcut);
  EXPECT_FALSE(v.left_corridor);
  EXPECT_DOUBLE_EQ(v.skipped.length_m, 28);
  EXPECT_NE(v.why.find("SHORTCUT"), std::string::npos) << v.why;
  EXPECT_NE(v.why.find("80-108 m"), std::string::npos) << v.why;
  flight.finished = false;
  flight.stopped_at = {0, 0, 2};
  const FlightVerdict short_of_the_end = JudgeFlight(criteria, flight);
  EXPECT_FALSE(short_of_the_end.shortcut) << "judged on where it stopped, not on what lies beyond";
  EXPECT_EQ(short_of_the_end.skipped.length_m, 0);
}

// An out-and-back lobe: east 20 m along y = 0, back west along y = 2, then
// on north from the lobe's root. Samples every 0.1 m, as a taught path's.
std::vector<Vec3> Lobe() {
  std::vector<Vec3> path;
  for (int i = 0; i <= 200; ++i) path.push_back({0.1 * i, 0, 2});
  for (int i = 0; i <= 20; ++i) path.push_back({20, 0.1 * i, 2});
  for (int i = 0; i <= 200; ++i) path.push_back({20 - 0.1 * i, 2, 2});
  for (int i = 0; i <= 200; ++i) path.push_back({0, 2 + 0.1 * i, 2});
  return path;
}

void Fly(TaughtPathCoverage* coverage, Vec3 from, const Vec3& to) {
  const double length = std::hypot(to.x - from.x, to.y - from.y);
  const int steps = static_cast<int>(length / 0.05) + 1;
  for (int i = 0; i <= steps; ++i) {
    const double f = static_cast<double>(i) / steps;
    coverage->Pass({from.x + f * (to.x - from.x), from.y + f * (to.y - from.y), 2});
  }
}

TEST(TaughtPathCoverage, SeesTheLobeACrossingJumpSkipped) {
  const std::vector<Vec3> path = Lobe();
  TaughtPathCoverage flown_all(path, 3.0);
  for (const Vec3& p : path) flown_all.Pass({p.x + 0.8, p.y - 0.5, p.z});  // off to one side, all of it
  EXPECT_EQ(flown_all.Skipped().length_m, 0);

  // Out along the lobe for 5 m, across to the return leg (never more than
  // 2 m off the taught path) and back, then north: the lobe's far end went by.
  TaughtPathCoverage shortcut(path, 3.0);
  Fly(&shortcut, {0, 0, 2}, {5, 0, 2});
  Fly(&shortcut, {5, 0, 2}, {5, 2, 2});
  Fly(&shortcut, {5, 2, 2}, {0, 2, 2});
  Fly(&shortcut, {0, 2, 2}, {0, 22, 2});
  const TaughtPathCoverage::Gap gap = shortcut.Skipped();
  // Passed within 3 m up to x = 8 on the way out and from x = 8 on the way
  // back: (20 - 8) * 2 + 2 m of the lobe between.
  EXPECT_NEAR(gap.length_m, 26, 0.3);
  EXPECT_NEAR(gap.from_m, 8, 0.3);
  EXPECT_NEAR(gap.to_m, 34, 0.3);
  EXPECT_NEAR(path[gap.from_sample].x, 8, 0.3);
  EXPECT_NEAR(path[gap.to_sample].x, 8, 0.3);
  EXPECT_EQ(path[gap.to_sample].y, 2) << "on the way back";
}

TEST(TaughtPathCoverage, OwesTheStartButNotTheUnreachedEnd) {
  const std::vector<Vec3> path = Lobe();
  TaughtPathCoverage stopped_early(path, 3.0);  // the whole lobe, then 8 m of the last leg's 20
  for (const Vec3& p : path) {
    if (p.y <= 10) stopped_early.Pass(p);
  }
  EXPECT_EQ(stopped_early.Skipped().length_m, 0) << "the rest was not gone by, it was never reached";

  TaughtPathCoverage joined_late(path, 3.0);  // set down 5 m off, joins the route at x = 10
  Fly(&joined_late, {10, -5, 2}, {10, 0, 2});
  Fly(&joined_late, {10, 0, 2}, {20, 0, 2});
  // Within 3 m of (10, 0) from x = 7 on: the 7 m before went by.
  EXPECT_NEAR(joined_late.Skipped().length_m, 7, 0.3) << "from the start to the first passed";

  TaughtPathCoverage kidnapped(path, 3.0, 221);  // set down on the return leg
  Fly(&kidnapped, {20, 2, 2}, {0, 2, 2});
  Fly(&kidnapped, {0, 2, 2}, {0, 22, 2});
  EXPECT_EQ(kidnapped.Skipped().length_m, 0) << "nothing before its start is owed";
}

}  // namespace
}  // namespace retrace::sim
