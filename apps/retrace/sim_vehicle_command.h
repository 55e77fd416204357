#pragma once

// `retrace sim vehicle`: after the simulator's teach, the simulated world
// becomes a PX4-like MAVLink vehicle with an H.264/RTP camera, for a
// separate `retrace fly` to fly (retrace::sim_vehicle does the work).

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "retrace/sim/simulation.h"

namespace retrace::cli {

struct SimVehicleArgs {
  std::string mavlink;                   // the companion: udpout://127.0.0.1:14540 as PX4 SITL
  std::string video = "127.0.0.1:5600";  // where the RTP video goes
  std::string sdp;                       // default OUT/camera.sdp
  double frame_rate_hz = 20;
  double max_seconds = 600;
  double wait_for_offboard_s = 60;
  std::vector<double> video_cut, link_cut;  // AT,FOR (seconds into OFFBOARD)
  double pilot_switch_at_s = -1;
  bool on_ground = false;         // disarmed below the start, for fly --takeoff
  std::string autopilot = "px4";  // or "ardupilot" (sim_vehicle::ParseFirmware)
  std::vector<double> wind;       // EAST,NORTH m/s, on top of the world's
};

void AddSimVehicleOptions(CLI::App* command, SimVehicleArgs* args);
// Flies the vehicle for `taught` (the route just taught at `route`); prints
// the verdict (JSON when `json`). Exit 0 only when it ended at the route's end.
int RunSimVehicle(const SimVehicleArgs& args, const sim::SimOptions& options, const std::string& out,
                  const std::string& route, const std::vector<sim::Sample>& taught, bool json);

}  // namespace retrace::cli
