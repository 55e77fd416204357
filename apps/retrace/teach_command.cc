// `retrace teach`: builds a route file from a recorded teach flight.
#include <filesystem>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/cli_validators.h"
#include "apps/retrace/fly_command.h"
#include "apps/retrace/route_commands.h"
#include "apps/retrace/telemetry_csv.h"
#include "retrace/core/image_header.h"
#include "retrace/navigator/navigator.h"
#include "retrace/navigator/navigator_options.h"
#ifdef RETRACE_HAVE_ROS_BAG
#include "retrace_ros/bag_import.h"
#endif

namespace retrace::cli {
namespace {

struct TeachArgs {
  std::string images;
  std::string video;
  std::string telemetry;
  std::string bag, image_topic, heading_topic, altitude_topic;
  std::string out;
  bool overwrite = false;
  TeachOptions options;
  LiveFlightArgs live;  // --camera and --mavlink: a piloted flight, live
  bool json = false;
  bool verbose = false;
};

int Report(const TeachArgs& args, int frames, int skipped, int keyframes) {
  if (args.json) {
    std::cout << nlohmann::json{{"route", args.out}, {"frames", frames}, {"skipped", skipped}, {"keyframes", keyframes}}
                     .dump()
              << "\n";
  } else {
    std::cout << fmt::format("{}: {} keyframes from {} frames ({} skipped)\n", args.out, keyframes, frames, skipped);
  }
  return kExitOk;
}

// The teach navigator with the command line's keyframe options.
std::unique_ptr<Navigator> TeachNavigator(const TeachArgs& args) {
  NavigatorOptions options;
  options.teach = args.options;
  return std::make_unique<Navigator>(options);
}

// Stops the teach and reports it; `failure` (when not OK) is the reason the
// flight ended early, with what the route kept.
// What the route file kept, for a teach that ended badly.
// What a stopped teach leaves, and whether it can be flown.
std::string Kept(const TeachArgs& args, const TeachTotals& totals) {
  if (totals.keyframes == 0) return "no route was written: " + args.out + " was not created";
  const std::string kept =
      fmt::format("{} keyframe{} kept in {}", totals.keyframes, totals.keyframes == 1 ? "" : "s", args.out);
  return totals.keyframes < 2 ? kept + ", too few to repeat: a route needs 2" : kept;
}

int FinishTeach(const TeachArgs& args, Navigator* navigator, const Status& failure, const FrameProblems& problems) {
  problems.PrintRest();
  TeachTotals totals;
  const Status finished = navigator->StopTeach(&totals);
  if (!failure.ok()) return Fail(failure.message() + " (" + Kept(args, totals) + ")");
  if (!finished.ok() && totals.keyframes == 0 && problems.count() > 0) {
    // Nothing recorded because nothing could be used: say that first.
    return Fail(fmt::format("no route was written ({} was not created): {} frame problem(s), the first: {}", args.out,
                            problems.count(), problems.first()));
  }
  if (!finished.ok()) return Fail(finished.message() + " (" + Kept(args, totals) + ")");
  return Report(args, totals.frames, problems.count(), totals.keyframes);
}

// A recorded ROS flight: frames and telemetry from the bag's topics.
int RunBagTeach(const TeachArgs& args) {
#ifdef RETRACE_HAVE_ROS_BAG
  ros_adapter::BagImportOptions options;
  options.bag = args.bag;
  if (!args.image_topic.empty()) options.image_topic = args.image_topic;
  if (!args.heading_topic.empty()) options.heading_topic = args.heading_topic;
  if (!args.altitude_topic.empty()) options.altitude_topic = args.altitude_topic;
  Status status = options.Check();
  if (!status.ok()) return Fail(status);
  if (!std::filesystem::exists(args.bag)) return Fail("no such bag file: " + args.bag);
  const std::unique_ptr<Navigator> navigator = TeachNavigator(args);
  status =
      navigator->StartTeach(args.out, args.overwrite, {{"source", args.bag}, {"image_topic", options.image_topic}});
  if (!status.ok()) return Fail(status);
  ros_adapter::BagImportResult result;
  {
    std::unique_ptr<ProgressBar> progress;
    result = ros_adapter::ImportBag(options, navigator.get(), [&](int, int total) {
      if (!progress) progress = std::make_unique<ProgressBar>("teach (bag)", total);
      progress->Advance();
    });
  }
  if (!result.first_skip_reason.empty()) {
    std::cerr << fmt::format("{} frame(s) skipped; the first because: {}\n", result.skipped, result.first_skip_reason);
  }
  TeachTotals totals;
  const Status finished = navigator->StopTeach(&totals);
  if (!result.status.ok()) {
    return Fail(result.status.message() + " (" + Kept(args, totals) + ")");
  }
  if (!finished.ok()) return Fail(finished);
  return Report(args, result.frames, result.skipped, totals.keyframes);
#else
  return Fail("this retrace was built without ROS (RETRACE_ROS=OFF), so it cannot read " + args.bag +
              "; install ROS 1 (scripts/retrace.sh does) and rebuild");
#endif
}

// A piloted flight, live: frames from the camera, heading and height from
// the autopilot, until Ctrl-C or the camera ends. retrace sends heartbeats
// only: the pilot flies.
int RunLiveTeach(const TeachArgs& args) {
  if (args.live.camera.empty() || args.live.mavlink.empty()) {
    return Fail("a live teach needs both --camera SRC and --mavlink URL");
  }
  if (!args.images.empty() || !args.video.empty() || !args.telemetry.empty() || !args.bag.empty()) {
    return Fail("--camera/--mavlink bring their own frames and telemetry; drop --images, --video, --telemetry, --bag");
  }
  const std::unique_ptr<Navigator> navigator = TeachNavigator(args);
  std::unique_ptr<mavlink::VehicleLink> link;
  CameraSource camera;
  Status status = OpenLiveFlight(args.live, &link, &camera);
  if (!status.ok()) return Fail(status);
  status =
      navigator->StartTeach(args.out, args.overwrite, {{"source", args.live.camera}, {"telemetry", args.live.mavlink}});
  if (!status.ok()) return Fail(status);
  std::cerr << fmt::format("retrace teach: {} from {} and {}; Ctrl-C ends the route\n", args.out, camera.Describe(),
                           link->Describe());
  LiveFlightArgs live = args.live;
  live.verb = "teach";
  const LiveFlightResult result = RunLiveFlight(live, navigator.get(), link.get(), &camera, nullptr);
  result.problems.PrintRest();
  return FinishTeach(args, navigator.get(), result.failure, result.frame_problems);
}

int RunTeach(const TeachArgs& args) {
  if (!args.live.camera.empty() || !args.live.mavlink.empty()) return RunLiveTeach(args);
  if (!args.bag.empty()) {
    if (!args.images.empty() || !args.video.empty() || !args.telemetry.empty()) {
      return Fail("--bag brings its own frames and telemetry; drop --images, --video and --telemetry");
    }
    return RunBagTeach(args);
  }
  if (args.telemetry.empty()) return Fail("--telemetry CSV is required (or --bag FLIGHT.bag)");
  if (args.images.empty() == args.video.empty()) return Fail("give exactly one of --images DIR and --video FILE");
  std::vector<TelemetryRow> rows;
  Status status = ReadTelemetryCsv(args.telemetry, &rows);
  if (!status.ok()) return Fail(status);
  cv::VideoCapture video;
  if (!args.video.empty()) {
    if (!std::filesystem::exists(args.video)) return Fail("no such video file: " + args.video);
    if (!video.open(args.video)) return Fail(args.video + " is not a video OpenCV can read");
    // The container's frame size, before a frame is decoded (a forged
    // header would have the decoder allocate what it claims).
    status = CheckImagePixels(static_cast<std::int64_t>(video.get(cv::CAP_PROP_FRAME_WIDTH)),
                              static_cast<std::int64_t>(video.get(cv::CAP_PROP_FRAME_HEIGHT)), MaxImagePixels(),
                              args.video + "'s frames");
    if (!status.ok()) return Fail(status);
  }
  const std::unique_ptr<Navigator> navigator = TeachNavigator(args);
  status =
      navigator->StartTeach(args.out, args.overwrite,
                            {{"source", args.video.empty() ? args.images : args.video}, {"telemetry", args.telemetry}});
  if (!status.ok()) return Fail(status);

  FrameProblems problems;
  int video_frame = -1;
  Status failure;
  cv::Mat frame;
  {
    ProgressBar progress("teach", static_cast<int>(rows.size()));
    for (const TelemetryRow& row : rows) {
      progress.Advance();
      cv::Mat image;
      if (video.isOpened()) {
        int wanted = -1;
        try {
          wanted = std::stoi(row.image);
        } catch (const std::exception&) {
        }
        if (wanted < 0 || wanted < video_frame) {
          problems.Report(
              fmt::format("line {}: '{}' is not a frame index after {}; skipped", row.line, row.image, video_frame));
          continue;
        }
        while (video_frame < wanted && video.read(frame)) ++video_frame;
        if (video_frame != wanted) {
          std::cerr << fmt::format("\nline {}: the video ends before frame {}\n", row.line, wanted);
          break;
        }
        image = frame;  // the navigator makes it grey
      } else {
        status = ReadImage((std::filesystem::path(args.images) / row.image).string(), &image);
        if (!status.ok()) {
          problems.Report("line " + std::to_string(row.line) + ": " + status.message() + "; frame skipped");
          continue;
        }
      }
      navigator->OnTelemetry(row.telemetry);
      const FrameResult step = navigator->OnFrame(image, row.telemetry.timestamp);
      if (args.verbose && step.status.ok()) {
        std::cerr << fmt::format("\n{}: {} features, match fraction {:.3f}, D {:.4f}{}", row.image, step.features,
                                 step.match_fraction, step.difference_rate,
                                 step.keyframe_added
                                     ? fmt::format(" -> keyframe {} ({})", step.keyframe_index, step.keyframe_reason)
                                     : std::string());
      }
      if (!step.status.ok()) {
        problems.Report("line " + std::to_string(row.line) + ": " + step.status.message());
        // A failed write (disk full) ends the teach; committed keyframes stay.
        if (step.status.code() == StatusCode::kIoError) {
          failure = step.status;
          break;
        }
      }
    }
  }
  return FinishTeach(args, navigator.get(), failure, problems);
}

}  // namespace

void AddTeachCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<TeachArgs>();
  CLI::App* cmd = app.add_subcommand(
      "teach",
      "Record a route from a teach flight (images or video + telemetry CSV, a ROS bag, or live: camera + MAVLink)");
  cmd->add_option("--images", args->images, "Folder of the flight's images");
  cmd->add_option("--video", args->video, "Video of the flight; the CSV's image column is the frame index");
  cmd->add_option("--telemetry", args->telemetry, "CSV: image,timestamp,heading_deg,altitude_m");
  cmd->add_option("--bag", args->bag, "A recorded ROS flight (rosbag) instead of images + CSV");
  // --camera and --mavlink (AddLiveFlightOptions, below): a piloted flight, live.
  cmd->add_option("--image-topic", args->image_topic, "Bag: camera topic (default ardrone/front/image_raw)");
  cmd->add_option("--heading-topic", args->heading_topic,
                  "Bag: sensor_msgs/Imu or std_msgs/Float64 degrees (default ardrone/imu)");
  cmd->add_option("--altitude-topic", args->altitude_topic,
                  "Bag: sensor_msgs/Range or std_msgs/Float64 metres (default sonar_height)");
  AddLiveFlightOptions(cmd, &args->live);
  cmd->add_option("--out", args->out, "Route file to create")->required();
  cmd->add_flag("--overwrite", args->overwrite, "Replace an existing route file");
  cmd->add_option("--min-match-fraction", args->options.min_match_fraction,
                  "New keyframe when fewer of the last keyframe's features match")
      ->capture_default_str();
  cmd->add_option("--min-difference-rate", args->options.min_difference_rate,
                  "New keyframe when D (Eq. 11) drops below this (0 = off)")
      ->capture_default_str();
  cmd->add_option("--every-n", args->options.every_n_frames, "Also a keyframe every N frames (0 = off)")
      ->capture_default_str();
  cmd->add_option("--max-height-change", args->options.max_height_change_m,
                  "Also a keyframe where the altimeter has moved this far from the last keyframe's height (m; 0 = off)")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  cmd->add_option("--threshold", args->options.extractor.detector.hessian_threshold, "Hessian threshold")
      ->capture_default_str();
  cmd->add_flag("!--no-thumbnails", args->options.thumbnails, "Do not store JPEG thumbnails");
  cmd->add_flag("--verbose", args->verbose, "Print every frame's match fraction and D on stderr");
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunTeach(*args); });
}

}  // namespace retrace::cli
