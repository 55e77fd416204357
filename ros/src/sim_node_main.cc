// retrace_sim_node: the closed-loop simulator on ROS topics. It publishes
// the camera, IMU heading and sonar height the way the AR.Drone driver
// does, and its optical flow's velocity over the ground as a body-frame
// TwistStamped (the AR.Drone's navdata has it too), and flies by whatever
// arrives on cmd_vel, so that retrace_node (or any other navigator) runs
// against it unchanged. Ground truth goes out on
// sim/pose for tests and plots, never to the navigator.
#include <cmath>
#include <string>

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/Range.h>
#include <std_msgs/Bool.h>

#include "retrace/sim/renderer.h"
#include "retrace/sim/vehicle.h"
#include "retrace/sim/world.h"
#include "ros/src/conversions.h"

namespace {

using namespace retrace::sim;
using retrace::ros_adapter::MessageFromGrey;
using retrace::ros_adapter::OrientationFromCompass;
using retrace::ros_adapter::TwistFromCommand;

// Beyond what a small drone flies in.
constexpr double kMaxWindMps = 10;

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "retrace_sim_node");
  ros::NodeHandle node, p("~");
  std::string world_file, image_topic = "ardrone/front/image_raw", imu_topic = "ardrone/imu",
                          range_topic = "sonar_height", cmd_vel_topic = "cmd_vel",
                          ground_velocity_topic = "ground_velocity";
  double rate_hz = 20, command_timeout_s = 0.5, speed_mps = 1.0;
  bool autopilot = false;
  p.param("world", world_file, world_file);
  p.param("rate", rate_hz, rate_hz);
  p.param("autopilot", autopilot, autopilot);  // fly the world's route by the scripted pilot (teach)
  p.param("autopilot_speed", speed_mps, speed_mps);
  p.param("command_timeout", command_timeout_s, command_timeout_s);
  p.param("image_topic", image_topic, image_topic);
  p.param("imu_topic", imu_topic, imu_topic);
  p.param("range_topic", range_topic, range_topic);
  p.param("cmd_vel_topic", cmd_vel_topic, cmd_vel_topic);
  p.param("ground_velocity_topic", ground_velocity_topic, ground_velocity_topic);
  // A steady wind (m/s towards the east and the north): the quadrotor is
  // flown through the air, as cmd_vel commands it.
  QuadrotorOptions quadrotor;
  p.param("wind_east", quadrotor.wind.x, quadrotor.wind.x);
  p.param("wind_north", quadrotor.wind.y, quadrotor.wind.y);
  if (!(std::abs(quadrotor.wind.x) <= kMaxWindMps && std::abs(quadrotor.wind.y) <= kMaxWindMps)) {
    ROS_FATAL("retrace_sim_node: ~wind_east and ~wind_north must be within %g m/s", kMaxWindMps);
    return 2;
  }
  // The camera: the AR.Drone's 640x360 by default; another size tests a
  // navigator flying a route taught with another camera mode.
  CameraOptions camera;
  p.param("width", camera.width, camera.width);
  p.param("height", camera.height, camera.height);
  p.param("diagonal_fov", camera.diagonal_fov_deg, camera.diagonal_fov_deg);
  if (!(camera.width >= 64 && camera.width <= 4096 && camera.height >= 48 && camera.height <= 4096)) {
    ROS_FATAL("retrace_sim_node: ~width and ~height must be in [64, 4096] x [48, 4096], not %dx%d", camera.width,
              camera.height);
    return 2;
  }
  if (!(rate_hz >= 1 && rate_hz <= 200)) {
    ROS_FATAL("retrace_sim_node: ~rate must be in [1, 200] Hz, not %g", rate_hz);
    return 2;
  }
  WorldOptions world_options;
  if (!world_file.empty()) {
    const retrace::Status status = ReadWorldOptions(world_file, &world_options);
    if (!status.ok()) {
      ROS_FATAL("retrace_sim_node: %s", status.message().c_str());
      return 2;
    }
  }
  retrace::Status checked = world_options.Check();
  if (checked.ok()) checked = camera.Check();
  if (!checked.ok()) {
    ROS_FATAL("retrace_sim_node: %s", checked.message().c_str());
    return 2;
  }
  const World world(world_options);
  Renderer renderer;
  const retrace::Status status = renderer.Init(world, camera);
  if (!status.ok()) {
    ROS_FATAL("retrace_sim_node: %s", status.message().c_str());
    return 1;
  }
  Quadrotor vehicle(&world, quadrotor);
  Sensors sensors;
  ScriptedPilot pilot(world.route(), speed_mps);
  vehicle.Reset(pilot.Start());

  ros::Publisher image_pub = node.advertise<sensor_msgs::Image>(image_topic, 1);
  ros::Publisher imu_pub = node.advertise<sensor_msgs::Imu>(imu_topic, 1);
  ros::Publisher range_pub = node.advertise<sensor_msgs::Range>(range_topic, 1);
  // Empty: no flow published, as a vehicle without one (an empty name
  // would make advertise() throw).
  ros::Publisher ground_velocity_pub;
  if (!ground_velocity_topic.empty()) {
    ground_velocity_pub = node.advertise<geometry_msgs::TwistStamped>(ground_velocity_topic, 1);
  }
  ros::Publisher pose_pub = node.advertise<geometry_msgs::PoseStamped>("sim/pose", 10);
  ros::Publisher done_pub = node.advertise<std_msgs::Bool>("sim/autopilot_done", 1, /*latch=*/true);
  geometry_msgs::Twist command;
  ros::WallTime command_time;
  ros::Subscriber cmd_sub =
      node.subscribe<geometry_msgs::Twist>(cmd_vel_topic, 1, [&](const geometry_msgs::TwistConstPtr& m) {
        command = *m;
        command_time = ros::WallTime::now();
      });
  ROS_INFO("retrace_sim_node: %s, %g Hz, %s", renderer.renderer_name(), rate_hz,
           autopilot ? "scripted pilot flying the route" : "flying by cmd_vel");

  const double dt = 1.0 / rate_hz;
  ros::WallRate rate(rate_hz);
  cv::Mat grey;
  bool reported_done = false;
  while (ros::ok()) {
    ros::spinOnce();
    const QuadrotorState& s = vehicle.state();
    retrace::VelocityCommand velocity;
    if (autopilot) {
      velocity = pilot.Command(s);
      if (pilot.done() && !reported_done) {
        std_msgs::Bool done;
        done.data = true;
        done_pub.publish(done);
        reported_done = true;
        ROS_INFO("retrace_sim_node: the scripted pilot reached the end of the route");
      }
    } else if (!command_time.isZero() && (ros::WallTime::now() - command_time).toSec() < command_timeout_s) {
      // Stale commands are dropped: the inner loop hovers, as the AR.Drone does.
      velocity.forward_mps = command.linear.x;
      velocity.lateral_mps = -command.linear.y;  // ROS: + = left
      velocity.vertical_mps = command.linear.z;
      velocity.yaw_rate_dps = -command.angular.z * 180 / M_PI;
    }
    const retrace::Status rendered = renderer.Render({s.position, s.heading_deg}, &grey);
    if (!rendered.ok()) {
      ROS_FATAL("retrace_sim_node: %s", rendered.message().c_str());
      return 1;
    }
    double heading = 0, altitude = 0, ahead_mps = 0, right_mps = 0;
    sensors.Read(s, dt, &heading, &altitude);
    sensors.ReadGroundVelocity(s, &ahead_mps, &right_mps);
    const ros::Time stamp = ros::Time::now();
    const sensor_msgs::Image image = MessageFromGrey(grey, stamp, "ardrone_base_frontcam");
    sensor_msgs::Imu imu;
    imu.header.stamp = stamp;
    imu.orientation = OrientationFromCompass(heading);
    sensor_msgs::Range range;
    range.header.stamp = stamp;
    range.radiation_type = sensor_msgs::Range::ULTRASOUND;
    range.min_range = 0.2f;
    range.max_range = 6.0f;
    range.range = static_cast<float>(altitude);
    geometry_msgs::TwistStamped ground_velocity;
    ground_velocity.header.stamp = stamp;
    ground_velocity.header.frame_id = "base_link";
    ground_velocity.twist = TwistFromCommand({ahead_mps, right_mps, 0, 0});
    geometry_msgs::PoseStamped pose;
    pose.header.stamp = stamp;
    pose.header.frame_id = "world";
    pose.pose.position.x = s.position.x;
    pose.pose.position.y = s.position.y;
    pose.pose.position.z = s.position.z;
    pose.pose.orientation = OrientationFromCompass(s.heading_deg);
    imu_pub.publish(imu);
    range_pub.publish(range);
    if (ground_velocity_pub) ground_velocity_pub.publish(ground_velocity);
    pose_pub.publish(pose);
    image_pub.publish(image);
    vehicle.Step(velocity, dt);
    rate.sleep();
  }
  return 0;
}
