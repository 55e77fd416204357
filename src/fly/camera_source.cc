#include "retrace/fly/camera_source.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>

#include <opencv2/videoio.hpp>

namespace retrace {
namespace {

bool AllDigits(const std::string& text) {
  return !text.empty() && text.size() < 6 &&
         std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// A file without a usable frame rate plays at this (a camera's usual).
constexpr double kDefaultFileFps = 30;
// Fewer frames than this per second from a file's header is not believed.
constexpr double kMinFileFps = 1, kMaxFileFps = 240;
// A network stream may take this long to show its first picture (an RTP
// receiver waits for the next key frame) ...
constexpr int kStreamOpenTimeoutMs = 15000;
// ... and a read that gets nothing for this long returns, so that a
// stalled stream is noticed (and retried) rather than waited on for ever.
constexpr int kStreamReadTimeoutMs = 1000;
// Opening a stalled stream again waits this long at a time, so that
// Close() is never held up for longer.
constexpr int kStreamReopenTimeoutMs = 5000;
constexpr auto kStreamRetryPause = std::chrono::milliseconds(50);
// A stream's read that took longer than this waited out a stall.
constexpr double kStaleAfterS = 0.5;

// FFmpeg opens an SDP file only with RTP and UDP on its protocol
// whitelist, which OpenCV passes from this variable (cap_ffmpeg_impl.hpp);
// no buffering: the navigator wants the newest picture, not a smooth one.
// A value the user set is kept.
void AllowRtpForSdp(const std::string& source) {
  if (std::filesystem::path(source).extension() != ".sdp") return;
  setenv("OPENCV_FFMPEG_CAPTURE_OPTIONS", "protocol_whitelist;file,rtp,udp|fflags;nobuffer|max_delay;0",
         /*overwrite=*/0);
}

}  // namespace

const char* CameraKindName(CameraKind kind) {
  switch (kind) {
    case CameraKind::kDeviceIndex: return "V4L2 device index";
    case CameraKind::kDevicePath: return "device";
    case CameraKind::kGStreamer: return "GStreamer pipeline";
    case CameraKind::kFile: return "video file";
    case CameraKind::kStream: return "network stream";
  }
  return "camera";
}

CameraKind ClassifyCameraSource(const std::string& source) {
  if (AllDigits(source)) return CameraKind::kDeviceIndex;
  if (source.find(" ! ") != std::string::npos) return CameraKind::kGStreamer;
  std::error_code error;
  if (std::filesystem::is_regular_file(source, error)) {
    // An SDP file describes a live RTP stream: it plays as it arrives.
    const std::filesystem::path path(source);
    return path.extension() == ".sdp" ? CameraKind::kStream : CameraKind::kFile;
  }
  if (source.find("://") != std::string::npos) return CameraKind::kStream;
  return CameraKind::kDevicePath;
}

Status CameraOptions::Check() const {
  if (source.empty()) return Status::InvalidArgument("camera: no source given (a device, a pipeline, a URL or a file)");
  if (max_pixels < 1 || max_pixels > kMaxImagePixels) {
    return Status::InvalidArgument("camera: max_pixels must be 1 to " + std::to_string(kMaxImagePixels));
  }
  return Status::Ok();
}

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct CameraSource::Impl {
  CameraOptions options;
  CameraKind kind = CameraKind::kDevicePath;
  cv::VideoCapture capture;
  std::thread reader;
  std::atomic<bool> stopping{false};
  mutable std::mutex mutex;
  std::condition_variable arrived;
  std::condition_variable taken;  // a lossless reader waits on it
  bool lossless = false;          // an unpaced file: every frame, at the consumer's pace
  std::optional<CameraFrame> newest;
  std::string ended;  // why the source stopped ("" while it runs)
  CameraCounters counters;
  double period_s = 0;  // pacing of a file; 0 = none

  void Read();
  void WaitUntilTaken();
  // Throws cv::Exception as VideoCapture::open may.
  void OpenStream(int open_timeout_ms) {
    AllowRtpForSdp(options.source);
    capture.open(
        options.source, cv::CAP_FFMPEG,
        {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, open_timeout_ms, cv::CAP_PROP_READ_TIMEOUT_MSEC, kStreamReadTimeoutMs});
  }
  void Finish(const std::string& why) {
    std::lock_guard lock(mutex);
    ended = why;
    arrived.notify_all();
  }
};

void CameraSource::Impl::Read() {
  std::uint64_t number = 0;
  double next_due = SteadySeconds();
  while (!stopping) {
    cv::Mat image;
    bool got = false;
    const double read_start = SteadySeconds();
    try {
      got = capture.read(image);
    } catch (const std::exception& e) {  // cv::Exception from a backend
      Finish(std::string("the source failed: ") + e.what());
      return;
    }
    if (!got && kind == CameraKind::kStream && !stopping) {
      // A stream that stalls (a video link dropping out) may come back;
      // FFmpeg's reader does not resume after its read timeout, so it is
      // opened again. The flight's camera timeout hovers meanwhile.
      {
        std::lock_guard lock(mutex);
        ++counters.stalls;
      }
      std::this_thread::sleep_for(kStreamRetryPause);
      try {
        capture.release();
        OpenStream(kStreamReopenTimeoutMs);
      } catch (const std::exception&) {
        // Still stalled: tried again on the next turn.
      }
      continue;
    }
    if (!got) {
      Finish(kind == CameraKind::kFile ? "the video file ended" : "the source stopped delivering frames");
      return;
    }
    if (kind == CameraKind::kStream && SteadySeconds() - read_start > kStaleAfterS) {
      // What a stream hands over after a long wait is what its decoder
      // held when the packets stopped: a picture of the past, with a
      // fresh stamp. Steering on it would be flying blind.
      std::lock_guard lock(mutex);
      ++counters.stale;
      continue;
    }
    if (period_s > 0) {  // a file plays as a camera would
      next_due += period_s;
      const double wait = next_due - SteadySeconds();
      if (wait > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    }
    if (lossless) WaitUntilTaken();
    std::lock_guard lock(mutex);
    ++counters.read;
    if (image.empty() || static_cast<std::int64_t>(image.total()) > options.max_pixels) {
      ++counters.refused;
      continue;
    }
    if (newest) ++counters.dropped;
    newest = CameraFrame{std::move(image), SteadySeconds(), number++};
    arrived.notify_all();
  }
}

void CameraSource::Impl::WaitUntilTaken() {
  std::unique_lock lock(mutex);
  taken.wait(lock, [this] { return !newest.has_value() || stopping; });
}

CameraSource::CameraSource() : impl_(std::make_unique<Impl>()) {}
CameraSource::~CameraSource() { Close(); }

Status CameraSource::Open(const CameraOptions& options) {
  Close();
  Status status = options.Check();
  if (!status.ok()) return status;
  impl_ = std::make_unique<Impl>();
  Impl& impl = *impl_;
  impl.options = options;
  impl.kind = ClassifyCameraSource(options.source);
  const std::string what = std::string(CameraKindName(impl.kind)) + " '" + options.source + "'";
  try {
    // One backend per kind, never CAP_ANY: probing every backend for a
    // path that is not there loads GStreamer, libusb camera drivers and
    // more (each leaking a little, and slow), and picks surprising ones.
    switch (impl.kind) {
      case CameraKind::kDeviceIndex: impl.capture.open(std::stoi(options.source), cv::CAP_V4L2); break;
      case CameraKind::kDevicePath: impl.capture.open(options.source, cv::CAP_V4L2); break;
      case CameraKind::kGStreamer: impl.capture.open(options.source, cv::CAP_GSTREAMER); break;
      case CameraKind::kFile: impl.capture.open(options.source, cv::CAP_FFMPEG); break;
      case CameraKind::kStream: impl.OpenStream(kStreamOpenTimeoutMs); break;
    }
  } catch (const std::exception& e) {
    return Status::IoError("camera: cannot open " + what + ": " + e.what());
  }
  if (!impl.capture.isOpened()) {
    const std::string hint = impl.kind == CameraKind::kGStreamer
                                 ? " (does this OpenCV have GStreamer? cv::getBuildInformation() says)"
                             : impl.kind == CameraKind::kDevicePath ? " (no such file or device?)"
                                                                    : "";
    return Status::IoError("camera: cannot open " + what + hint);
  }
  // Refused at once rather than frame by frame: a source whose every
  // frame is too large would otherwise look like a camera that sends nothing.
  const double width = impl.capture.get(cv::CAP_PROP_FRAME_WIDTH), height = impl.capture.get(cv::CAP_PROP_FRAME_HEIGHT);
  if (width * height > static_cast<double>(options.max_pixels)) {
    impl.capture.release();
    return Status::InvalidArgument("camera: " + what + " delivers " + std::to_string(static_cast<long>(width)) + "x" +
                                   std::to_string(static_cast<long>(height)) + " frames, over the limit of " +
                                   std::to_string(options.max_pixels) + " pixels");
  }
  impl.lossless = impl.kind == CameraKind::kFile && !options.pace_files;
  if (impl.kind == CameraKind::kFile && options.pace_files) {
    const double fps = impl.capture.get(cv::CAP_PROP_FPS);
    impl.period_s = 1.0 / (fps >= kMinFileFps && fps <= kMaxFileFps ? fps : kDefaultFileFps);
  }
  impl.reader = std::thread([&impl] { impl.Read(); });
  return Status::Ok();
}

Status CameraSource::Next(CameraFrame* frame, std::chrono::milliseconds timeout) {
  Impl& impl = *impl_;
  std::unique_lock lock(impl.mutex);
  impl.arrived.wait_for(lock, timeout, [&] { return impl.newest.has_value() || !impl.ended.empty(); });
  if (impl.newest) {
    *frame = std::move(*impl.newest);
    impl.newest.reset();
    ++impl.counters.delivered;
    impl.taken.notify_all();
    return Status::Ok();
  }
  if (!impl.ended.empty()) return Status::FailedPrecondition("camera '" + impl.options.source + "': " + impl.ended);
  return Status::NotFound("camera '" + impl.options.source + "': no frame within " + std::to_string(timeout.count()) +
                          " ms");
}

CameraCounters CameraSource::counters() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->counters;
}

std::string CameraSource::Describe() const {
  return std::string(CameraKindName(impl_->kind)) + " " + impl_->options.source;
}

void CameraSource::Close() {
  if (!impl_) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->taken.notify_all();
  if (impl_->reader.joinable()) impl_->reader.join();
  impl_->capture.release();
}

}  // namespace retrace
