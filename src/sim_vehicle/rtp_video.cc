#include "retrace/sim_vehicle/rtp_video.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
}

namespace retrace::sim_vehicle {
namespace {

std::string AvError(int code) {
  char text[AV_ERROR_MAX_STRING_SIZE] = "";
  av_strerror(code, text, sizeof text);
  return text;
}

// Fits a typical 1500-byte MTU with IP, UDP and RTP headers to spare.
constexpr int kRtpPacketBytes = 1200;

}  // namespace

Status RtpVideoOptions::Check() const {
  if (host.empty() || host.find_first_of("/?&@ ") != std::string::npos) {
    return Status::InvalidArgument("video: host '" + host + "' is not a host name or address");
  }
  if (port < 1 || port > 65535) return Status::InvalidArgument("video: port must be 1 to 65535");
  if (width < 16 || height < 16 || width > 4096 || height > 4096 || width % 2 || height % 2) {
    return Status::InvalidArgument("video: width and height must be even, 16 to 4096");
  }
  if (!(frame_rate_hz >= 1 && frame_rate_hz <= 120)) return Status::InvalidArgument("video: frame rate 1 to 120 Hz");
  if (!(key_frame_interval_s >= 0.1 && key_frame_interval_s <= 10)) {
    return Status::InvalidArgument("video: key_frame_interval_s must be 0.1 to 10");
  }
  if (bit_rate_kbps < 100 || bit_rate_kbps > 100000)
    return Status::InvalidArgument("video: bit rate 100 to 100000 kbps");
  return Status::Ok();
}

struct RtpVideoSender::Impl {
  RtpVideoOptions options;
  AVFormatContext* muxer = nullptr;
  AVCodecContext* encoder = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  bool header_written = false;

  ~Impl() {
    av_packet_free(&packet);
    av_frame_free(&frame);
    avcodec_free_context(&encoder);
    if (muxer) {
      // The RTP muxer frees its packet buffer in its trailer (FFmpeg's
      // rtpenc.c); what the encoder still holds is not sent.
      if (header_written) av_write_trailer(muxer);
      if (muxer->pb) avio_closep(&muxer->pb);
      avformat_free_context(muxer);
    }
  }
  Status OpenEncoder();
  Status OpenMuxer(std::string* sdp);
  Status Drain();
};

Status RtpVideoSender::Impl::OpenEncoder() {
  // x264 by name: FFmpeg's other H.264 encoders are hardware ones that a
  // simulator's machine rarely has.
  const AVCodec* codec = avcodec_find_encoder_by_name("libx264");
  if (!codec) return Status::FailedPrecondition("video: this FFmpeg has no libx264 H.264 encoder");
  encoder = avcodec_alloc_context3(codec);
  frame = av_frame_alloc();
  packet = av_packet_alloc();
  if (!encoder || !frame || !packet) return Status::Internal("video: out of memory opening the encoder");
  const int fps = static_cast<int>(std::lround(options.frame_rate_hz));
  encoder->width = options.width;
  encoder->height = options.height;
  encoder->time_base = {1, fps};
  encoder->framerate = {fps, 1};
  encoder->pix_fmt = AV_PIX_FMT_YUV420P;
  encoder->gop_size = std::max(1, static_cast<int>(std::lround(options.key_frame_interval_s * fps)));
  encoder->max_b_frames = 0;  // no reordering: each frame leaves as soon as it is encoded
  encoder->bit_rate = static_cast<std::int64_t>(options.bit_rate_kbps) * 1000;
  encoder->thread_count = 1;  // the simulator's loop owns the other core
  av_opt_set(encoder->priv_data, "preset", "ultrafast", 0);
  av_opt_set(encoder->priv_data, "tune", "zerolatency", 0);
  int code = avcodec_open2(encoder, codec, nullptr);
  if (code < 0) return Status::Internal("video: cannot open the H.264 encoder: " + AvError(code));
  frame->format = AV_PIX_FMT_YUV420P;
  frame->width = options.width;
  frame->height = options.height;
  code = av_frame_get_buffer(frame, 0);
  if (code < 0) return Status::Internal("video: no frame buffer: " + AvError(code));
  // Grey: the chroma planes are neutral once and for all.
  for (int plane = 1; plane < 3; ++plane) {
    for (int y = 0; y < options.height / 2; ++y) {
      std::memset(frame->data[plane] + y * frame->linesize[plane], 128, static_cast<std::size_t>(options.width / 2));
    }
  }
  return Status::Ok();
}

Status RtpVideoSender::Impl::OpenMuxer(std::string* sdp) {
  const std::string url =
      "rtp://" + options.host + ":" + std::to_string(options.port) + "?pkt_size=" + std::to_string(kRtpPacketBytes);
  int code = avformat_alloc_output_context2(&muxer, nullptr, "rtp", url.c_str());
  if (code < 0 || !muxer) return Status::Internal("video: no RTP muxer: " + AvError(code));
  stream = avformat_new_stream(muxer, nullptr);
  if (!stream) return Status::Internal("video: out of memory adding the stream");
  stream->time_base = encoder->time_base;
  code = avcodec_parameters_from_context(stream->codecpar, encoder);
  if (code >= 0) code = avio_open(&muxer->pb, url.c_str(), AVIO_FLAG_WRITE);
  if (code < 0) return Status::IoError("video: cannot open " + url + ": " + AvError(code));
  code = avformat_write_header(muxer, nullptr);
  if (code < 0) return Status::IoError("video: cannot start the RTP stream: " + AvError(code));
  header_written = true;
  char text[4096] = "";
  code = av_sdp_create(&muxer, 1, text, sizeof text);
  if (code < 0) return Status::Internal("video: cannot describe the stream (SDP): " + AvError(code));
  *sdp = text;
  return Status::Ok();
}

Status RtpVideoSender::Impl::Drain() {
  for (;;) {
    int code = avcodec_receive_packet(encoder, packet);
    if (code == AVERROR(EAGAIN) || code == AVERROR_EOF) return Status::Ok();
    if (code < 0) return Status::Internal("video: encoding failed: " + AvError(code));
    av_packet_rescale_ts(packet, encoder->time_base, stream->time_base);
    packet->stream_index = stream->index;
    code = av_write_frame(muxer, packet);
    av_packet_unref(packet);
    // A receiver not yet listening makes the kernel refuse a datagram now
    // and then (ECONNREFUSED): a live stream goes on, as a camera would.
    if (code < 0 && code != AVERROR(ECONNREFUSED)) return Status::IoError("video: sending failed: " + AvError(code));
  }
}

RtpVideoSender::RtpVideoSender() = default;
RtpVideoSender::~RtpVideoSender() = default;

Status RtpVideoSender::Open(const RtpVideoOptions& options) {
  impl_.reset();
  Status status = options.Check();
  if (!status.ok()) return status;
  // x264 reports its CPU and profile at FFmpeg's default level on every
  // open; the vehicle's console is for the flight. (A process-wide
  // setting: the simulated vehicle is the only FFmpeg user in its process.)
  av_log_set_level(AV_LOG_ERROR);
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  status = impl->OpenEncoder();
  if (status.ok()) status = impl->OpenMuxer(&sdp_);
  if (!status.ok()) return status;
  impl_ = std::move(impl);
  frames_ = 0;
  return Status::Ok();
}

Status RtpVideoSender::WriteSdp(const std::string& path) const {
  if (!impl_) return Status::FailedPrecondition("video: not open");
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    out << sdp_ << "\n";
    if (!out.flush()) return Status::IoError("video: cannot write " + partial);
  }
  std::error_code error;
  std::filesystem::rename(partial, path, error);
  if (error) return Status::IoError("video: cannot write " + path + ": " + error.message());
  return Status::Ok();
}

Status RtpVideoSender::Send(const cv::Mat& grey) {
  if (!impl_) return Status::FailedPrecondition("video: not open");
  Impl& impl = *impl_;
  if (grey.type() != CV_8UC1 || grey.cols != impl.options.width || grey.rows != impl.options.height) {
    return Status::InvalidArgument("video: a frame must be 8-bit grey, " + std::to_string(impl.options.width) + "x" +
                                   std::to_string(impl.options.height));
  }
  int code = av_frame_make_writable(impl.frame);
  if (code < 0) return Status::Internal("video: frame buffer: " + AvError(code));
  for (int y = 0; y < grey.rows; ++y) {
    std::memcpy(impl.frame->data[0] + y * impl.frame->linesize[0], grey.ptr(y), static_cast<std::size_t>(grey.cols));
  }
  impl.frame->pts = static_cast<std::int64_t>(frames_);
  code = avcodec_send_frame(impl.encoder, impl.frame);
  if (code < 0) return Status::Internal("video: encoder refused a frame: " + AvError(code));
  ++frames_;
  return impl.Drain();
}

}  // namespace retrace::sim_vehicle
