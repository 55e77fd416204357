#pragma once

// `retrace fly` and the live half of `retrace teach` (--camera --mavlink):
// one loop, the library's Flight, over a camera and an autopilot link.

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/repeat_csv.h"
#include "retrace/fly/camera_source.h"
#include "retrace/fly/flight.h"
#include "retrace/mavlink/vehicle_link.h"
#include "retrace/navigator/navigator.h"
#include "retrace/repeat/speed_policy.h"

namespace retrace::cli {

struct LiveFlightArgs {
  std::string verb = "fly";  // in the status line
  std::string route;
  std::string camera;
  std::string mavlink;
  std::string out = "fly";
  int start_segment = -1;
  bool set_mode = false;
  bool arm = false;
  double takeoff_height_m = 0;  // 0: the pilot takes off
  double hover_after_stop_s = 1.0;
  double max_seconds = 0;
  double cruise_speed_mps = SpeedPolicyOptions{}.cruise_speed_mps;
  bool json = false;
};

struct LiveFlightResult {
  FlightEnd end = FlightEnd::kRunning;
  std::string end_reason;
  double seconds = 0;
  int frames = 0;
  int setpoints = 0;
  int keyframes = 0;  // teaching
  // Repeating: frames that were lost or relocalizing, and frames starved
  // of features and extracted again equalized (ExposureOptions).
  int frames_not_tracking = 0, frames_equalized = 0;
  RepeatState final_state = RepeatState::kRelocalizing;
  int final_segment = -1;
  CameraCounters camera;
  mavlink::ParserCounters link;
  Status failure;  // a teach write that failed (a full disk): the flight ended on it
  FrameProblems problems{3, FrameProblems::Layout::kOwnLines};        // the link's and the camera's
  FrameProblems frame_problems{5, FrameProblems::Layout::kOwnLines};  // frames the navigator refused
};

// The link and the camera `args` name.
Status OpenLiveFlight(const LiveFlightArgs& args, std::unique_ptr<mavlink::VehicleLink>* link, CameraSource* camera);
// Flies (or teaches, with the navigator teaching) until the route ends, the
// camera ends, the pilot takes over, or Ctrl-C; a status line a second on
// stderr; repeat.csv rows to `csv` when given.
LiveFlightResult RunLiveFlight(const LiveFlightArgs& args, Navigator* navigator, mavlink::VehicleLink* link,
                               CameraSource* camera, RepeatCsv* csv);

// --camera and --mavlink, shared with `retrace teach`.
void AddLiveFlightOptions(CLI::App* cmd, LiveFlightArgs* args);
void AddFlyCommand(CLI::App& app, int* exit_code);

}  // namespace retrace::cli
