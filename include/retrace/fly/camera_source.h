#pragma once

// A live camera for `retrace fly` and `retrace teach --camera`, through
// OpenCV's videoio: a V4L2 device, a GStreamer pipeline, an RTSP / UDP / SDP
// stream (FFmpeg), or a video file for a dry run. A thread reads frames as
// fast as they come and keeps only the newest: the navigator must see the
// present, not a queue of the past.
//
// A network stream is expected at 2 frames a second or more (a drone's
// downlink runs at 20-30): a read that waits over 0.5 s is taken for a
// stall, and the picture it returns is dropped as stale (counted), so a
// slower stream would deliver nothing. A read that gets nothing for 1 s
// reopens the stream.

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "retrace/core/image.h"
#include "retrace/core/status.h"

namespace retrace {

// What a camera source string names: all digits a V4L2 device index; a
// string with " ! " a GStreamer pipeline (ending in appsink); an existing
// file a video file, but an .sdp file (an RTP stream's description) and
// anything with "://" a network stream; else a device path such as
// /dev/video0. Devices open through V4L2, pipelines through GStreamer,
// files and streams through FFmpeg.
enum class CameraKind { kDeviceIndex, kDevicePath, kGStreamer, kFile, kStream };
const char* CameraKindName(CameraKind kind);
CameraKind ClassifyCameraSource(const std::string& source);

struct CameraOptions {
  std::string source;
  // A video file plays at its own frame rate, as a camera would (a dry
  // run); off, it is read as fast as the navigator takes frames, and then
  // no frame is dropped (a teach from a recorded flight).
  bool pace_files = true;
  // Frames larger than this are refused, not handed on.
  std::int64_t max_pixels = kMaxImagePixels;
  Status Check() const;
};

struct CameraFrame {
  cv::Mat image;             // as the source delivers it (BGR or grey)
  double stamp_s = 0;        // SteadySeconds() when it was read
  std::uint64_t number = 0;  // 0, 1, 2 ... as read from the source
};

struct CameraCounters {
  std::uint64_t read = 0;       // frames the source gave
  std::uint64_t delivered = 0;  // handed to Next()
  std::uint64_t dropped = 0;    // replaced by a newer one before anyone took them
  std::uint64_t refused = 0;    // empty or over max_pixels
  std::uint64_t stalls = 0;     // a stream's reads that timed out (it is opened again)
  std::uint64_t stale = 0;      // a stream's frames that came out of a stall: not handed on
};

// The clock of frame stamps (and of the flight loop): steady, in seconds.
double SteadySeconds();

class CameraSource {
 public:
  CameraSource();
  ~CameraSource();  // stops the reader
  CameraSource(const CameraSource&) = delete;
  CameraSource& operator=(const CameraSource&) = delete;

  // Opens the source and starts reading. The Status names the source and
  // what failed (no such device, a pipeline OpenCV's build cannot run).
  Status Open(const CameraOptions& options);
  // The newest frame not yet taken, waiting up to `timeout`. NotFound when
  // none came in time; FailedPrecondition once the source has ended (a
  // file's end, a device gone), with why.
  Status Next(CameraFrame* frame, std::chrono::milliseconds timeout);
  CameraCounters counters() const;
  std::string Describe() const;
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace retrace
