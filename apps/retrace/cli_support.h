#pragma once

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace::cli {

// Exit codes of the retrace tool.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the work failed (bad input, I/O)
inline constexpr int kExitUsage = 2;    // the command line was wrong (CLI11)

// A CSV field as RFC 4180 writes it: quoted (inner quotes doubled) when it
// holds a comma, a quote or a line break, as it is otherwise. CsvQuoted
// always quotes (free text such as an error message).
std::string CsvField(const std::string& text);
std::string CsvQuoted(const std::string& text);

// Per-frame problems of a long run: the first `shown` printed in full, the
// rest counted, so that a million missing images print a few lines and a
// count instead of a million lines.
class FrameProblems {
 public:
  // Where the messages appear: after a progress bar's line (a blank line
  // first, so a message does not run on from the bar), or on their own.
  enum class Layout { kBesideProgressBar, kOwnLines };
  explicit FrameProblems(int shown = 5, Layout layout = Layout::kBesideProgressBar) : shown_(shown), layout_(layout) {}
  void Report(const std::string& message);
  int count() const { return count_; }
  const std::string& first() const { return first_; }
  // "N more like these" on stderr when some were not printed.
  void PrintRest() const;

 private:
  int shown_;
  Layout layout_;
  int count_ = 0;
  std::string first_;
};

// While alive, SIGINT and SIGTERM ask the command to stop (hover, then stop
// sending; or end a simulated vehicle's run) instead of killing the process
// mid-command. One at a time: the flag is the process's.
class StopOnSignal {
 public:
  StopOnSignal();
  ~StopOnSignal();
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;
  // Turns true on a signal; readable from any thread.
  const std::atomic<bool>* flag() const;
  // True once per signal.
  bool TakeRequest();

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

// Prints "retrace: <message>" to stderr and returns kExitFailure.
int Fail(const std::string& message);
int Fail(const Status& status);

// Reads an image for the feature engine, in grey. A missing file, a
// directory, or bytes OpenCV cannot decode each get their own message. The
// size the file's header declares is checked against MaxImagePixels()
// before anything is decoded (core/image_header.h); JPEGs are decoded by
// TurboJPEG, which refuses a truncated one (imgcodecs only warns).
Status ReadImage(const std::string& path, cv::Mat* image);

// The pixel limit of ReadImage: kMaxImagePixels unless the user lowered it
// (`retrace --max-image-megapixels`).
std::int64_t MaxImagePixels();
void SetMaxImagePixels(std::int64_t pixels);

// Reads an image in grey and scales it to `size` (the taught resolution)
// when it differs: repeat may run a camera mode other than teach's, and
// features are compared in the taught image's pixels. Area averaging when
// shrinking, bilinear when enlarging. The aspect ratio must agree within 2 %
// (else the field of view differs and no scale makes the images comparable).
Status ReadImageAtSize(const std::string& path, cv::Size size, cv::Mat* image);

// `count` images of a folder taken every `step` files from `offset` (cycling
// when the folder is short), in grey and resized to `size`: route and
// query frames for the benchmarks.
Status LoadFramesResized(const std::string& directory, int step, int offset, int count, cv::Size size,
                         std::vector<cv::Mat>* frames);

// The image files of a folder (png, jpg, jpeg, bmp, tif, tiff, pgm, ppm;
// any case), sorted by file name. An empty or missing folder is an error.
Status ListImages(const std::string& directory, std::vector<std::string>* paths);

// A one-line progress bar on stderr for long work. On a terminal it redraws
// in place; otherwise (CI logs) it prints a line every 10 %.
class ProgressBar {
 public:
  ProgressBar(std::string label, int total);
  ~ProgressBar();
  void Advance(int steps = 1);
  void Finish();

 private:
  void Draw();
  std::string label_;
  int total_;
  int done_ = 0;
  int last_decile_ = -1;
  bool terminal_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace retrace::cli
