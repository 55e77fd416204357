// retrace-repeat-memory ROUTE FRAMES_DIR [START_SEGMENT]
//
// Repeats a route over a folder of JPEG frames with the retrace library and
// nothing else, and prints one JSON object with the process's peak resident
// memory. This is what an on-board process needs to repeat the route, the
// figure the seed paper gives (66 MB); `retrace bench repeat` runs it.
//
// Why not `retrace repeat` itself: the CLI links OpenCV's imgcodecs,
// videoio and highgui for its plots, videos and image folders, and Debian's
// builds of them load ~270 shared libraries (GDAL, GDCM, ffmpeg, GStreamer,
// poppler ...) worth ~68 MB resident before main() runs. A flying process
// takes frames from its camera driver; this one decodes them with
// libjpeg-turbo, as the library does its thumbnails.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "retrace/core/jpeg.h"
#include "retrace/core/process_memory.h"
#include "retrace/navigator/navigator.h"

namespace {

namespace fs = std::filesystem;

int Fail(const std::string& message) {
  std::fprintf(stderr, "retrace-repeat-memory: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr,
                 "usage: retrace-repeat-memory ROUTE FRAMES_DIR [START_SEGMENT]\n"
                 "  repeats ROUTE over the .jpg frames of FRAMES_DIR (taught size, name order)\n"
                 "  and prints {\"peak_rss_mb\": ...} as JSON\n");
    return 2;
  }
  std::vector<fs::path> frames;
  std::error_code error;
  // Error codes throughout (the range-for's ++ throws); a folder named
  // like a frame is no frame.
  for (fs::directory_iterator it(argv[2], error), end; !error && it != end; it.increment(error)) {
    std::string extension = it->path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
    std::error_code entry_error;
    if ((extension == ".jpg" || extension == ".jpeg") && it->is_regular_file(entry_error)) {
      frames.push_back(it->path());
    }
  }
  if (error) return Fail(std::string(argv[2]) + ": " + error.message());
  if (frames.empty()) return Fail(std::string(argv[2]) + " holds no .jpg frames");
  std::sort(frames.begin(), frames.end());

  int start_segment = -1;
  if (argc == 4) {
    char* end = nullptr;
    const long parsed = std::strtol(argv[3], &end, 10);
    if (end == argv[3] || *end != '\0' || parsed < 0 || parsed > 1000000) {
      return Fail(std::string("START_SEGMENT must be a segment number, not '") + argv[3] + "'");
    }
    start_segment = static_cast<int>(parsed);
  }
  // The navigator a flying process runs, with the library's defaults.
  retrace::Navigator navigator;
  retrace::Status status =
      start_segment >= 0 ? navigator.StartRepeat(argv[1], start_segment) : navigator.StartRepeat(argv[1]);
  if (!status.ok()) return Fail(status.ToString());
  const retrace::RepeatRouteSummary route = *navigator.repeat_route();
  const int keyframes = route.keyframes;
  const double heading = route.start_heading_deg;
  const double altitude = route.start_altitude_m;

  int tracked = 0, most_resident = 0;
  std::vector<std::uint8_t> jpeg;
  cv::Mat frame;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    std::error_code size_error;
    const std::uintmax_t size = fs::file_size(frames[i], size_error);
    // No frame of kMaxImagePixels compresses to more than this.
    if (size_error || size > (std::uintmax_t{retrace::kMaxImagePixels} << 3)) {
      return Fail(frames[i].string() + ": cannot read it, or too large for a frame");
    }
    std::ifstream file(frames[i], std::ios::binary);
    jpeg.resize(size);
    if (!file.read(reinterpret_cast<char*>(jpeg.data()), static_cast<std::streamsize>(size))) {
      return Fail(frames[i].string() + ": cannot read it");
    }
    status = retrace::DecodeJpeg(jpeg, &frame);
    if (!status.ok()) return Fail(frames[i].string() + ": " + status.ToString());
    const double t = 0.05 * static_cast<double>(i);
    navigator.OnTelemetry({t, heading, altitude});
    const retrace::FrameResult step = navigator.OnFrame(frame, t);
    if (!step.status.ok()) return Fail(frames[i].string() + ": " + step.status.ToString());
    tracked += step.state == retrace::RepeatState::kTracking ? 1 : 0;
    most_resident = std::max(most_resident, step.keyframes_in_memory);
  }
  std::printf(
      "{\"peak_rss_mb\": %.2f, \"keyframes\": %d, \"frames\": %zu, \"tracked\": %d, "
      "\"most_keyframes_in_memory\": %d}\n",
      retrace::PeakResidentMb(), keyframes, frames.size(), tracked, most_resident);
  return 0;
}
