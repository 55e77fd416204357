#pragma once

// A drone's video downlink: H.264 over RTP/UDP, as PX4's simulated and many
// real cameras send it (port 5600 by convention), with an SDP file that
// OpenCV's FFmpeg backend (and so `retrace fly --camera FILE.sdp`) opens.
// Encoding and RTP packetisation are FFmpeg's (libavcodec with libx264,
// libavformat's RTP muxer); this class only feeds them grey frames.

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "retrace/core/status.h"

namespace retrace::sim_vehicle {

struct RtpVideoOptions {
  std::string host = "127.0.0.1";  // where the receiver listens
  int port = 5600;
  int width = 640, height = 360;  // even, as 4:2:0 needs
  double frame_rate_hz = 20;
  // A key frame (with SPS/PPS in band) this often: a receiver that joins
  // late, or loses packets, sees a picture again within this many seconds.
  double key_frame_interval_s = 1.0;
  int bit_rate_kbps = 2000;
  Status Check() const;
};

// "v=0 ... m=video PORT RTP/AVP 96 ... a=rtpmap:96 H264/90000 ...": what a
// receiver needs to open the stream, from FFmpeg's av_sdp_create.
class RtpVideoSender {
 public:
  RtpVideoSender();
  ~RtpVideoSender();  // frames the encoder still holds are not sent: a live stream just stops
  RtpVideoSender(const RtpVideoSender&) = delete;
  RtpVideoSender& operator=(const RtpVideoSender&) = delete;

  // Opens the encoder and the UDP socket. Fails naming what is missing
  // (no H.264 encoder in this FFmpeg, a bad host).
  Status Open(const RtpVideoOptions& options);
  const std::string& sdp() const { return sdp_; }
  // Writes sdp() to `path` (atomically: a receiver never reads half of it).
  Status WriteSdp(const std::string& path) const;
  // Encodes and sends one 8-bit grey frame of the opened size.
  Status Send(const cv::Mat& grey);
  std::uint64_t frames_sent() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string sdp_;
  std::uint64_t frames_ = 0;
};

}  // namespace retrace::sim_vehicle
