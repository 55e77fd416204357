#include "ros/src/retrace_node.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <cv_bridge/cv_bridge.h>
#include <std_msgs/String.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/core/statistics.h"
#include "ros/src/conversions.h"

namespace retrace::ros_adapter {
namespace {

// A message stamp, or the time it arrived where the publisher left it empty.
ros::Time StampOrNow(const ros::Time& stamp) { return stamp.isZero() ? ros::Time::now() : stamp; }

// Runs one callback's body so that nothing escapes into ROS's spinner: an
// exception (a bad message OpenCV or ROS itself throws on) becomes an error
// on ~status, and the node goes on.
template <class Body>
void Guarded(const char* where, const Body& body, const std::function<void(const std::string&)>& report) {
  try {
    body();
  } catch (const std::exception& e) {
    report(std::string(where) + ": " + e.what());
  } catch (...) {
    report(std::string(where) + ": an unknown exception");
  }
}

}  // namespace

Status ReadParams(const ros::NodeHandle& p, NodeParams* params) {
  p.param("image_topic", params->image_topic, params->image_topic);
  p.param("compressed", params->compressed, params->compressed);
  p.param("heading_topic", params->heading_topic, params->heading_topic);
  p.param("heading_type", params->heading_type, params->heading_type);
  p.param("altitude_topic", params->altitude_topic, params->altitude_topic);
  p.param("altitude_type", params->altitude_type, params->altitude_type);
  p.param("ground_velocity_topic", params->ground_velocity_topic, params->ground_velocity_topic);
  p.param("cmd_vel_topic", params->cmd_vel_topic, params->cmd_vel_topic);
  p.param("twist_stamped", params->twist_stamped, params->twist_stamped);
  p.param("cmd_vel_frame_id", params->cmd_vel_frame_id, params->cmd_vel_frame_id);
  p.param("route", params->route, params->route);
  p.param("mode", params->mode, params->mode);
  p.param("overwrite", params->overwrite, params->overwrite);
  p.param("frame_timeout", params->frame_timeout_s, params->frame_timeout_s);
  if (!(params->frame_timeout_s > 0)) return Status::InvalidArgument("~frame_timeout must be > 0 s");
  // Unset parameters keep the library's defaults.
  NavigatorTuning& n = params->navigator;
  auto optional = [&p](const char* name, std::optional<double>* value) {
    double v = 0;
    if (p.getParam(name, v)) *value = v;
  };
  optional("cruise_speed", &n.cruise_speed_mps);
  optional("eta1", &n.eta1);
  optional("eta2", &n.eta2);
  optional("min_match_fraction", &n.min_match_fraction);
  optional("yaw_gain", &n.yaw_gain_per_s);
  optional("climb_gain", &n.climb_gain_per_s);
  optional("max_telemetry_age", &n.max_telemetry_age_s);
  optional("hover_when_lost", &n.hover_when_lost_s);
  std::string frame_fit;
  if (p.getParam("frame_fit", frame_fit)) n.frame_fit = frame_fit;
  if (params->heading_type != "imu" && params->heading_type != "float64") {
    return Status::InvalidArgument("~heading_type must be 'imu' or 'float64', not '" + params->heading_type + "'");
  }
  if (params->altitude_type != "range" && params->altitude_type != "float64") {
    return Status::InvalidArgument("~altitude_type must be 'range' or 'float64', not '" + params->altitude_type + "'");
  }
  if (params->mode != "idle" && params->mode != "teach" && params->mode != "repeat") {
    return Status::InvalidArgument("~mode must be 'idle', 'teach' or 'repeat', not '" + params->mode + "'");
  }
  Status status;
  MakeNavigator(n, &status);
  return status;
}

RetraceNode::RetraceNode(ros::NodeHandle node, ros::NodeHandle private_node, NodeParams params)
    : node_(std::move(node)), private_node_(std::move(private_node)), params_(std::move(params)), transport_(node_) {
  Status status;
  navigator_ = MakeNavigator(params_.navigator, &status);
  // ReadParams refused what cannot make a navigator; a node built from
  // unchecked parameters still gets one, with the defaults.
  if (navigator_ == nullptr) {
    ROS_ERROR("retrace: %s; using the defaults", status.message().c_str());
    navigator_ = std::make_unique<Navigator>();
  }
}

RetraceNode::~RetraceNode() {
  {
    std::lock_guard lock(slot_mutex_);
    stopping_ = true;
  }
  slot_ready_.notify_all();
  if (worker_.joinable()) worker_.join();
  // A route being taught is closed with its last frame as the final
  // keyframe: a node shut down mid-teach keeps what it recorded.
  if (navigator_->mode() == NavigatorMode::kTeaching) navigator_->StopTeach();
}

Status RetraceNode::Start() {
  cmd_vel_ = params_.twist_stamped ? node_.advertise<geometry_msgs::TwistStamped>(params_.cmd_vel_topic, 1)
                                   : node_.advertise<geometry_msgs::Twist>(params_.cmd_vel_topic, 1);
  status_ = private_node_.advertise<std_msgs::String>("status", 10);
  image_transport::ImageTransport private_transport(private_node_);
  debug_image_ = private_transport.advertise("debug_image", 1);
  // Queues of one: the newest message is the only one worth having.
  if (params_.compressed) {
    compressed_subscriber_ = node_.subscribe(params_.image_topic + "/compressed", 1, &RetraceNode::OnCompressed, this);
  } else {
    image_subscriber_ = transport_.subscribe(params_.image_topic, 1, &RetraceNode::OnImage, this);
  }
  if (params_.heading_type == "imu") {
    heading_subscriber_ =
        node_.subscribe<sensor_msgs::Imu>(params_.heading_topic, 1, [this](const sensor_msgs::ImuConstPtr& m) {
          Guarded(
              "heading", [&] { navigator_->OnHeading(CompassFromImu(*m), StampOrNow(m->header.stamp).toSec()); },
              [this](const std::string& e) { PublishError(e); });
        });
  } else {
    heading_subscriber_ =
        node_.subscribe<std_msgs::Float64>(params_.heading_topic, 1, [this](const std_msgs::Float64ConstPtr& m) {
          Guarded(
              "heading", [&] { navigator_->OnHeading(m->data, ros::Time::now().toSec()); },
              [this](const std::string& e) { PublishError(e); });
        });
  }
  if (params_.altitude_type == "range") {
    altitude_subscriber_ =
        node_.subscribe<sensor_msgs::Range>(params_.altitude_topic, 1, [this](const sensor_msgs::RangeConstPtr& m) {
          Guarded(
              "altitude", [&] { navigator_->OnAltitude(m->range, StampOrNow(m->header.stamp).toSec()); },
              [this](const std::string& e) { PublishError(e); });
        });
  } else {
    altitude_subscriber_ =
        node_.subscribe<std_msgs::Float64>(params_.altitude_topic, 1, [this](const std_msgs::Float64ConstPtr& m) {
          Guarded(
              "altitude", [&] { navigator_->OnAltitude(m->data, ros::Time::now().toSec()); },
              [this](const std::string& e) { PublishError(e); });
        });
  }
  if (!params_.ground_velocity_topic.empty()) {
    ground_velocity_subscriber_ = node_.subscribe<geometry_msgs::TwistStamped>(
        params_.ground_velocity_topic, 1, [this](const geometry_msgs::TwistStampedConstPtr& m) {
          Guarded(
              "ground velocity",
              [&] {
                double forward = 0, right = 0;
                GroundVelocityFromTwist(m->twist, &forward, &right);
                navigator_->OnGroundVelocity(forward, right, StampOrNow(m->header.stamp).toSec());
              },
              [this](const std::string& e) { PublishError(e); });
        });
  }
  auto serve = [this](const char* name, std::function<Status()> action) {
    services_.push_back(private_node_.advertiseService<std_srvs::Trigger::Request, std_srvs::Trigger::Response>(
        name, [this, name, action](std_srvs::Trigger::Request&, std_srvs::Trigger::Response& response) {
          return Service(name, action, response);
        }));
  };
  serve("start_teach", [this] {
    private_node_.getParam("route", params_.route);  // `rosparam set` between flights
    return navigator_->StartTeach(params_.route, params_.overwrite, {{"source", "retrace_node"}});
  });
  serve("stop_teach", [this] { return navigator_->StopTeach(); });
  serve("start_repeat", [this] {
    private_node_.getParam("route", params_.route);
    return navigator_->StartRepeat(params_.route);
  });
  serve("stop_repeat", [this] {
    Status status = navigator_->StopRepeat();
    if (status.ok()) PublishHover();
    return status;
  });
  serve("relocalize", [this] { return navigator_->Relocalize(); });
  worker_ = std::thread([this] { Work(); });
  last_frame_wall_s_ = ros::WallTime::now().toSec();
  watchdog_ = node_.createWallTimer(ros::WallDuration(params_.frame_timeout_s), [this](const ros::WallTimerEvent&) {
    Guarded(
        "camera watchdog", [&] { CheckFramesArrive(); }, [this](const std::string& e) { PublishError(e); });
  });

  if (params_.mode == "teach")
    return navigator_->StartTeach(params_.route, params_.overwrite, {{"source", "retrace_node"}});
  if (params_.mode == "repeat") return navigator_->StartRepeat(params_.route);
  return Status::Ok();
}

bool RetraceNode::Service(const char* name, const std::function<Status()>& action,
                          std_srvs::Trigger::Response& response) {
  Status status;
  Guarded(
      name, [&] { status = action(); }, [&status](const std::string& e) { status = Status::Internal(e); });
  response.success = status.ok();
  response.message = status.ok() ? std::string(name) + ": done, now " + NavigatorModeName(navigator_->mode())
                                 : std::string(name) + ": " + status.message();
  if (!status.ok()) ROS_ERROR("retrace %s", response.message.c_str());
  return true;  // the call itself worked; `success` says whether the action did
}

template <class Message>
void RetraceNode::Receive(const Message& message) {
  Frame frame{cv::Mat(), StampOrNow(message.header.stamp)};
  const Status status = FrameFromMessage(message, &frame.image);
  if (status.ok()) {
    Offer(std::move(frame));
  } else {
    PublishError(status.message());
  }
}

void RetraceNode::OnImage(const sensor_msgs::ImageConstPtr& message) {
  Guarded(
      "camera frame", [&] { Receive(*message); }, [this](const std::string& e) { PublishError(e); });
}
void RetraceNode::OnCompressed(const sensor_msgs::CompressedImageConstPtr& message) {
  Guarded(
      "camera frame", [&] { Receive(*message); }, [this](const std::string& e) { PublishError(e); });
}

void RetraceNode::CheckFramesArrive() {
  const double silent_s = ros::WallTime::now().toSec() - last_frame_wall_s_;
  const NavigatorMode mode = navigator_->mode();
  if (mode == NavigatorMode::kIdle || silent_s < params_.frame_timeout_s) return;
  if (mode == NavigatorMode::kRepeating) PublishHover();
  const std::string topic = params_.compressed ? params_.image_topic + "/compressed" : params_.image_topic;
  PublishError("no camera frames on " + node_.resolveName(topic) + " for " + std::to_string(silent_s) +
               " s; is the camera publishing?");
}

void RetraceNode::Offer(Frame frame) {
  last_frame_wall_s_ = ros::WallTime::now().toSec();
  {
    std::lock_guard lock(slot_mutex_);
    if (slot_) ++dropped_;  // the worker did not get to it: only the newest counts
    slot_ = std::move(frame);
  }
  slot_ready_.notify_one();
}

void RetraceNode::Work() {
  for (;;) {
    Frame frame;
    {
      std::unique_lock lock(slot_mutex_);
      slot_ready_.wait(lock, [this] { return stopping_ || slot_.has_value(); });
      if (stopping_) return;
      frame = std::move(*slot_);
      slot_.reset();
    }
    Guarded(
        "frame processing", [&] { Process(frame); },
        [this](const std::string& e) {
          if (navigator_->mode() == NavigatorMode::kRepeating) PublishHover();
          PublishError(e);
        });
  }
}

void RetraceNode::Process(const Frame& frame) {
  ++frames_;
  const auto start = std::chrono::steady_clock::now();
  if (last_width_ != 0 && (frame.image.cols != last_width_ || frame.image.rows != last_height_)) {
    ROS_WARN("retrace: camera frames changed size from %dx%d to %dx%d", last_width_, last_height_, frame.image.cols,
             frame.image.rows);
  }
  last_width_ = frame.image.cols;
  last_height_ = frame.image.rows;
  const FrameResult result = navigator_->OnFrame(frame.image, frame.stamp.toSec());
  // The navigator's command: zero (hover) for a frame it could not use.
  if (result.has_command) PublishCommand(result.command, frame.stamp);
  // In doubles: a stamp far from now (a broken clock, a forged message)
  // would overflow ros::Duration, which throws.
  const double latency_ms = (ros::Time::now().toSec() - frame.stamp.toSec()) * 1000;
  const double processing_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (!result.status.ok()) ROS_ERROR_THROTTLE(2, "retrace: %s", result.status.message().c_str());
  if (result.mode != NavigatorMode::kIdle) {
    PublishStatus(result, latency_ms, processing_ms);
    if (debug_image_.getNumSubscribers() > 0) PublishDebugImage(frame, result);
  }
}

void RetraceNode::PublishCommand(const VelocityCommand& command, const ros::Time& stamp) {
  if (!params_.twist_stamped) {
    cmd_vel_.publish(TwistFromCommand(command));
    return;
  }
  // REP 147: a body-frame velocity for MAVROS's setpoint_velocity/cmd_vel
  // (the frame id tells it the axes are the vehicle's).
  geometry_msgs::TwistStamped stamped;
  stamped.header.stamp = stamp;
  stamped.header.frame_id = params_.cmd_vel_frame_id;
  stamped.twist = TwistFromCommand(command);
  cmd_vel_.publish(stamped);
}

void RetraceNode::PublishHover() { PublishCommand({}, ros::Time::now()); }

void RetraceNode::PublishStatus(const FrameResult& result, double latency_ms, double processing_ms) {
  latencies_ms_.push_back(latency_ms);
  if (latencies_ms_.size() > 100) latencies_ms_.pop_front();
  nlohmann::json status = {{"mode", NavigatorModeName(result.mode)},
                           {"ok", result.status.ok()},
                           {"message", result.status.message()},
                           {"frames", frames_.load()},
                           {"dropped_frames", dropped_.load()},
                           {"latency_ms", latency_ms},
                           {"latency_median_ms", Median({latencies_ms_.begin(), latencies_ms_.end()})},
                           {"processing_ms", processing_ms}};
  if (result.mode == NavigatorMode::kRepeating) {
    status["state"] = RepeatStateName(result.state);
    status["segment"] = result.segment;
    status["candidates"] = result.candidates;
    status["scores"] = result.scores;
    status["entropy"] = result.entropy;
    status["matches"] = result.matched_points.size();
    status["forward_mps"] = result.command.forward_mps;
    status["yaw_rate_dps"] = result.command.yaw_rate_dps;
    status["vertical_mps"] = result.command.vertical_mps;
    status["lost_s"] = result.lost_for_s;
    status["hovering_lost"] = result.hovering_lost;
  } else {
    status["state"] = "teaching";
    status["keyframes"] = result.keyframes;
    status["keyframe_added"] = result.keyframe_added;
    status["match_fraction"] = result.match_fraction;
  }
  std_msgs::String message;
  message.data = status.dump();
  status_.publish(message);
}

void RetraceNode::PublishError(const std::string& text) {
  ROS_ERROR_THROTTLE(2, "retrace: %s", text.c_str());
  std_msgs::String message;
  message.data =
      nlohmann::json{{"mode", NavigatorModeName(navigator_->mode())}, {"ok", false}, {"message", text}}.dump();
  status_.publish(message);
}

void RetraceNode::PublishDebugImage(const Frame& frame, const FrameResult& result) {
  cv_bridge::CvImage debug;
  debug.header.stamp = frame.stamp;
  debug.encoding = "bgr8";
  // The matches are in the pixels of the frame the navigator saw (the
  // route's camera size), so they are drawn on that frame.
  const cv::Mat& seen = result.frame.empty() ? frame.image : result.frame;
  if (seen.channels() == 1) {
    cv::cvtColor(seen, debug.image, cv::COLOR_GRAY2BGR);
  } else {
    debug.image = seen.clone();
  }
  for (std::size_t i = 0; i < result.matched_points.size() && i < result.keyframe_points.size(); ++i) {
    cv::line(debug.image, result.keyframe_points[i], result.matched_points[i], {255, 160, 0}, 1, cv::LINE_AA);
    cv::circle(debug.image, result.matched_points[i], 3, {0, 230, 255}, 1, cv::LINE_AA);
  }
  const std::string text =
      result.mode == NavigatorMode::kRepeating
          ? std::string(RepeatStateName(result.state)) + "  segment " + std::to_string(result.segment)
          : "teaching  keyframes " + std::to_string(result.keyframes);
  cv::putText(debug.image, text, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {255, 255, 255}, 1, cv::LINE_AA);
  debug_image_.publish(debug.toImageMsg());
}

}  // namespace retrace::ros_adapter
