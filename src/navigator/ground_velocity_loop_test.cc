#include "retrace/navigator/ground_velocity_loop.h"

#include <cmath>
#include <utility>

#include <gtest/gtest.h>

namespace retrace {
namespace {

// A vehicle commanded through the air, as sim::Quadrotor is: its air
// velocity follows the command through a first-order lag, and the wind
// (east, north) adds to it over the ground.
struct AirCommandedVehicle {
  double heading_deg = 0;
  double air_forward = 0, air_lateral = 0;
  double wind_east = 0, wind_north = 0;
  double east = 0, north = 0;  // position
  void Fly(const VelocityCommand& command, double dt) {
    const double follow = 1 - std::exp(-dt / 0.5);
    air_forward += (command.forward_mps - air_forward) * follow;
    air_lateral += (command.lateral_mps - air_lateral) * follow;
    east += (GroundEast()) * dt;
    north += (GroundNorth()) * dt;
  }
  double Psi() const { return heading_deg * M_PI / 180; }
  double GroundEast() const { return air_forward * std::sin(Psi()) + air_lateral * std::cos(Psi()) + wind_east; }
  double GroundNorth() const { return air_forward * std::cos(Psi()) - air_lateral * std::sin(Psi()) + wind_north; }
  Telemetry Measure(double t) const {
    Telemetry telemetry{t, heading_deg, 2.0};
    telemetry.forward_speed_mps = GroundEast() * std::sin(Psi()) + GroundNorth() * std::cos(Psi());
    telemetry.lateral_speed_mps = GroundEast() * std::cos(Psi()) - GroundNorth() * std::sin(Psi());
    return telemetry;
  }
};

// Flies `seconds` at 20 Hz asking for `forward` m/s over the ground.
void FlyFor(GroundVelocityLoop* loop, AirCommandedVehicle* vehicle, double forward, double seconds, double* t,
            GroundVelocityCorrection* last = nullptr) {
  for (int i = 0; i < static_cast<int>(seconds * 20); ++i, *t += 0.05) {
    VelocityCommand command;
    command.forward_mps = forward;
    const GroundVelocityCorrection correction = loop->Correct(vehicle->Measure(*t), &command);
    if (last != nullptr) *last = correction;
    vehicle->Fly(command, 0.05);
  }
}

TEST(GroundVelocityLoop, HoldsTheSetPointOverTheGroundInACrossWind) {
  AirCommandedVehicle open_loop, closed_loop;
  for (AirCommandedVehicle* v : {&open_loop, &closed_loop}) v->wind_east = 1.0;  // heading north, wind from the west
  GroundVelocityLoop loop;
  double t = 0;
  GroundVelocityCorrection last;
  FlyFor(&loop, &closed_loop, 1.0, 20, &t, &last);
  for (int i = 0; i < 400; ++i) open_loop.Fly({1.0, 0, 0, 0}, 0.05);
  EXPECT_NEAR(open_loop.east, 20, 0.5) << "without the loop the wind carries it off";
  EXPECT_LT(std::abs(closed_loop.east), 2.0) << "with it the drift is the loop's first seconds only";
  EXPECT_NEAR(closed_loop.north, 20, 1.5);
  EXPECT_TRUE(last.active);
  EXPECT_NEAR(last.wind_east_mps, 1.0, 0.02) << "the integral is the wind";
  EXPECT_NEAR(last.wind_north_mps, 0, 0.02);
  EXPECT_NEAR(last.lateral_mps, -1.0, 0.02) << "into the wind: to the left";
  const double east_before = closed_loop.east;
  closed_loop.heading_deg = 90;  // a turn on the spot: the wind is now behind
  FlyFor(&loop, &closed_loop, 0, 5, &t, &last);
  EXPECT_NEAR(last.forward_mps, -1.0, 0.02) << "the wind is kept in the world's frame";
  EXPECT_LT(std::abs(closed_loop.east - east_before), 0.3) << "a hover in the wind stays put";
}

// A PI loop on the velocity leaves a gust's displacement in place (1 m
// for 1 m/s at integral_per_s 1); the drift term takes it back.
TEST(GroundVelocityLoop, TakesBackTheSidewaysDriftOfAGustWhenAsked) {
  auto after_gust = [](double drift_gain, double leak_s) {
    GroundVelocityLoopOptions options;
    options.drift_gain_per_s = drift_gain;
    options.drift_leak_s = leak_s;
    GroundVelocityLoop loop(options);
    AirCommandedVehicle vehicle;  // heading north
    double t = 0;
    FlyFor(&loop, &vehicle, 1.0, 5, &t);
    vehicle.wind_east = 1.0;  // a gust from the west: to the right
    GroundVelocityCorrection last;
    FlyFor(&loop, &vehicle, 1.0, 20, &t, &last);
    return std::make_pair(vehicle.east, last.drift_m);
  };
  EXPECT_NEAR(after_gust(0, 10).first, 1.0, 0.1) << "gust / integral_per_s, left in place";
  EXPECT_LT(std::abs(after_gust(0.25, 10).first), 0.3) << "most of it taken back within 20 s";
  // Without the leak the drift it reports is the displacement it measured
  // (to a frame's motion), and it is taken back.
  const auto [east, drift] = after_gust(0.25, 1000);
  EXPECT_LT(std::abs(east), 0.1);
  EXPECT_NEAR(drift, east, 0.06);
}

TEST(GroundVelocityLoop, RestsWithoutAGroundVelocityAndRestartsAfterAGap) {
  GroundVelocityLoop loop;
  VelocityCommand command{0.8, 0.1, 0.2, 5};
  Telemetry telemetry{0, 10, 2};
  telemetry.forward_speed_mps = 0.3;  // no sideways speed
  EXPECT_FALSE(loop.Correct(telemetry, &command).active);
  EXPECT_EQ(command.forward_mps, 0.8);
  EXPECT_EQ(command.lateral_mps, 0.1);
  for (double broken : {std::nan(""), 1e9}) {
    telemetry.lateral_speed_mps = broken;
    EXPECT_FALSE(loop.Correct(telemetry, &command).active) << broken;
  }
  telemetry.lateral_speed_mps = 0.6;
  for (int i = 0; i < 40; ++i) {
    telemetry.timestamp = i * 0.05;
    command = {0.8, 0.1, 0.2, 5};
    loop.Correct(telemetry, &command);
  }
  EXPECT_EQ(command.vertical_mps, 0.2) << "climb and yaw are not the loop's";
  EXPECT_EQ(command.yaw_rate_dps, 5);
  const GroundVelocityCorrection learnt = loop.Correct(telemetry, &command);
  EXPECT_GT(std::hypot(learnt.wind_east_mps, learnt.wind_north_mps), 0.5);
  telemetry.timestamp += 2;  // two seconds without a frame
  command = {0.8, 0.1, 0, 0};
  const GroundVelocityCorrection restarted = loop.Correct(telemetry, &command);
  EXPECT_EQ(restarted.wind_east_mps, 0);
  EXPECT_EQ(restarted.wind_north_mps, 0);
  EXPECT_NEAR(restarted.forward_mps, 0.5 * (0.8 - 0.3), 1e-12) << "the proportional part only";
  GroundVelocityLoopOptions off;
  off.enabled = false;
  GroundVelocityLoop resting(off);
  command = {0.8, 0.1, 0, 0};
  EXPECT_FALSE(resting.Correct(telemetry, &command).active);
  EXPECT_EQ(command.forward_mps, 0.8);
}

TEST(GroundVelocityLoop, OptionsSayWhatIsWrong) {
  EXPECT_TRUE(GroundVelocityLoopOptions{}.Check().ok());
  GroundVelocityLoopOptions bad;
  bad.integral_per_s = std::nan("");
  EXPECT_FALSE(bad.Check().ok());
  bad = {};
  bad.max_correction_mps = -1;
  EXPECT_FALSE(bad.Check().ok());
  bad = {};
  bad.drift_leak_s = 0;
  EXPECT_NE(bad.Check().message().find("drift_leak_s"), std::string::npos);
  bad = {};
  bad.max_gap_s = 0;
  EXPECT_NE(bad.Check().message().find("max_gap_s"), std::string::npos);
}

}  // namespace
}  // namespace retrace
