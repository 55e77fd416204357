// `retrace teach`: builds a route file from a recorded teach flight.
#include <filesystem>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "apps/retrace/cli_support.h"
#include "apps/retrace/route_commands.h"
#include "apps/retrace/telemetry_csv.h"
#include "retrace/route/teach_recorder.h"

namespace retrace::cli {
namespace {

struct TeachArgs {
  std::string images;
  std::string video;
  std::string telemetry;
  std::string out;
  bool overwrite = false;
  TeachOptions options;
  bool json = false;
  bool verbose = false;
};

int RunTeach(const TeachArgs& args) {
  if (args.images.empty() == args.video.empty()) return Fail("give exactly one of --images DIR and --video FILE");
  std::vector<TelemetryRow> rows;
  Status status = ReadTelemetryCsv(args.telemetry, &rows);
  if (!status.ok()) return Fail(status);
  cv::VideoCapture video;
  if (!args.video.empty()) {
    if (!std::filesystem::exists(args.video)) return Fail("no such video file: " + args.video);
    if (!video.open(args.video)) return Fail(args.video + " is not a video OpenCV can read");
  }
  TeachRecorder teach;
  RouteInfo info;
  info.metadata["source"] = args.video.empty() ? args.images : args.video;
  info.metadata["telemetry"] = args.telemetry;
  status = teach.Start(args.out, args.options, info, args.overwrite);
  if (!status.ok()) return Fail(status);

  int skipped = 0, video_frame = -1;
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
          std::cerr << fmt::format("\nline {}: '{}' is not a frame index after {}; skipped\n", row.line,
                                   row.image, video_frame);
          ++skipped;
          continue;
        }
        while (video_frame < wanted && video.read(frame)) ++video_frame;
        if (video_frame != wanted) {
          std::cerr << fmt::format("\nline {}: the video ends before frame {}\n", row.line, wanted);
          break;
        }
        cv::cvtColor(frame, image, cv::COLOR_BGR2GRAY);
      } else {
        status = ReadImage((std::filesystem::path(args.images) / row.image).string(), &image);
        if (!status.ok()) {
          std::cerr << "\nline " << row.line << ": " << status.message() << "; frame skipped\n";
          ++skipped;
          continue;
        }
      }
      const TeachStep step = teach.Offer(image, row.telemetry);
      if (args.verbose && step.status.ok()) {
        std::cerr << fmt::format("\n{}: {} features, match fraction {:.3f}, D {:.4f}{}", row.image,
                                 step.features, step.match_fraction, step.difference_rate,
                                 step.keyframe_added ? fmt::format(" -> keyframe {} ({})", step.keyframe_index, step.reason)
                                                     : std::string());
      }
      if (!step.status.ok()) {
        std::cerr << "\nline " << row.line << ": " << step.status.message() << "\n";
        ++skipped;
        // A failed write (disk full) ends the teach; committed keyframes stay.
        if (step.status.code() == StatusCode::kIoError) break;
      }
    }
  }
  const int frames = teach.frames();
  status = teach.Finish();
  const int keyframes = teach.keyframes();
  if (!status.ok()) return Fail(status.message() + " (" + std::to_string(keyframes) + " keyframes kept in " + args.out + ")");
  if (args.json) {
    std::cout << nlohmann::json{{"route", args.out}, {"frames", frames}, {"skipped", skipped},
                                {"keyframes", keyframes}}
                     .dump()
              << "\n";
  } else {
    std::cout << fmt::format("{}: {} keyframes from {} frames ({} skipped)\n", args.out, keyframes, frames, skipped);
  }
  return kExitOk;
}

}  // namespace

void AddTeachCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<TeachArgs>();
  CLI::App* cmd = app.add_subcommand("teach", "Record a route from a teach flight (images or video + telemetry)");
  cmd->add_option("--images", args->images, "Folder of the flight's images");
  cmd->add_option("--video", args->video, "Video of the flight; the CSV's image column is the frame index");
  cmd->add_option("--telemetry", args->telemetry, "CSV: image,timestamp,heading_deg,altitude_m")->required();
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
  cmd->add_option("--threshold", args->options.extractor.detector.hessian_threshold, "Hessian threshold")
      ->capture_default_str();
  cmd->add_flag("!--no-thumbnails", args->options.thumbnails, "Do not store JPEG thumbnails");
  cmd->add_flag("--verbose", args->verbose, "Print every frame's match fraction and D on stderr");
  cmd->add_flag("--json", args->json, "Print one JSON object with the figures");
  cmd->callback([args, exit_code] { *exit_code = RunTeach(*args); });
}

}  // namespace retrace::cli
