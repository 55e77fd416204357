// retrace on real ROS topics: a private rosmaster on loopback, the
// simulator node and retrace_node as separate processes, and rosbag.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/Range.h>
#include <std_msgs/Float64.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "retrace/sim/renderer.h"
#include "retrace/sim/world.h"
#include "ros/src/conversions.h"
#include "ros/test/ros_test_support.h"

// This file is C++17 (ROS 1 headers are not C++20), so retrace's C++20
// API is reached the way a user reaches it: through the retrace CLI.

namespace retrace {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::vector<sim::Vec3> kShortRoute = {{0, -40, 2.0}, {3, -28, 2.2}, {0, -16, 2.5}};

// Runs the retrace CLI; with `out`, its stdout parsed as JSON.
::testing::AssertionResult RunCli(const std::string& arguments, const std::string& folder, nlohmann::json* out) {
  const std::string json_path = folder + "/cli.json", log = folder + "/cli.log";
  const std::string command = std::string(RETRACE_CLI) + " " + arguments + " > " + json_path + " 2> " + log;
  if (std::system(command.c_str()) != 0) {
    std::ifstream in(log);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    return ::testing::AssertionFailure() << command << " failed: " << text;
  }
  if (out == nullptr) return ::testing::AssertionSuccess();
  std::ifstream in(json_path);
  *out = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (out->is_discarded()) return ::testing::AssertionFailure() << command << " printed no JSON";
  return ::testing::AssertionSuccess();
}

// The taught ground truth `retrace sim teach` wrote: x, y of every frame.
std::vector<sim::Vec3> ReadTaughtPath(const std::string& csv) {
  std::vector<sim::Vec3> path;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    sim::Vec3 p;
    double t = 0;
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &t, &p.x, &p.y, &p.z) == 4) path.push_back(p);
  }
  return path;
}

using ros_adapter::MessageFromGrey;

class RosGraph : public ::testing::Test {
 protected:
  static void TearDownTestSuite() { ros_test::StopPrivateGraph(); }
  void SetUp() override {
    folder_ = (fs::temp_directory_path() / ("retrace_ros_" + std::to_string(getpid()))).string();
    fs::create_directories(folder_);
    const std::string error = ros_test::StartPrivateGraph(RETRACE_ROSMASTER, folder_);
    if (error.find("no rosmaster") != std::string::npos) GTEST_SKIP() << error;
    ASSERT_EQ(error, "");
    const Status status = renderer_.Init(world_);
    if (status.code() == StatusCode::kFailedPrecondition) GTEST_SKIP() << status.message();
    ASSERT_TRUE(status.ok()) << status.ToString();
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(folder_);  // kept for its logs otherwise
  }

  bool Call(const std::string& service, std::string* message) {
    std_srvs::Trigger trigger;
    EXPECT_TRUE(ros::service::waitForService(service, 10000)) << service;
    EXPECT_TRUE(ros::service::call(service, trigger)) << service;
    *message = trigger.response.message;
    return trigger.response.success;
  }

  void FlyTheShortRoute(const std::string& teach_args, const std::vector<std::string>& sim_node_args, int deadline_s);

  std::string folder_;
  sim::World world_;
  sim::Renderer renderer_;
};

// The diagonal field of view that gives a width x height camera the same
// horizontal view as the simulator's default camera at 640x480 (92 degrees
// diagonal): a 16:9 mode reading fewer rows of the same sensor.
double SameHorizontalViewFov(int width, int height) {
  const double taught_focal = 400 / std::tan(46 * M_PI / 180);  // half of 640x480's diagonal
  const double focal = taught_focal * width / 640;
  return 2 * std::atan(std::hypot(width, height) / 2 / focal) * 180 / M_PI;
}

// Teaches the short route with `retrace sim teach` (teach_args), then
// repeats it through ROS: sim node -> topics -> retrace_node -> cmd_vel ->
// sim node, the sim node started with `sim_node_args`.
void RosGraph::FlyTheShortRoute(const std::string& teach_args, const std::vector<std::string>& sim_node_args,
                                int deadline_s) {
  const std::string world_file = folder_ + "/world.json";
  nlohmann::json world = {{"route", nlohmann::json::array()}};
  for (const sim::Vec3& w : kShortRoute) world["route"].push_back({w.x, w.y, w.z});
  std::ofstream(world_file) << world.dump();
  ASSERT_TRUE(
      RunCli("sim teach --world " + world_file + " --out " + folder_ + "/teach " + teach_args, folder_, nullptr));
  const std::string route = folder_ + "/teach/route.db";
  ASSERT_TRUE(std::filesystem::exists(route)) << "retrace sim teach wrote no route";
  const std::vector<sim::Vec3> taught = ReadTaughtPath(folder_ + "/teach/teach_truth.csv");
  ASSERT_GT(taught.size(), 100u);

  std::vector<std::string> states;
  double latency_median_ms = 0;
  long frames = 0, dropped = 0;
  std::string last_error;
  ros::NodeHandle node;
  ros::Subscriber status =
      node.subscribe<std_msgs::String>("retrace_node/status", 50, [&](const std_msgs::StringConstPtr& m) {
        const nlohmann::json j = nlohmann::json::parse(m->data);
        if (j.contains("state")) states.push_back(j["state"].get<std::string>());
        if (!j.value("ok", true)) last_error = j.value("message", "");
        latency_median_ms = j.value("latency_median_ms", 0.0);
        frames = j.value("frames", 0L);
        dropped = j.value("dropped_frames", 0L);
      });
  double cross_max = 0;
  int poses = 0;
  ros::Subscriber pose =
      node.subscribe<geometry_msgs::PoseStamped>("sim/pose", 50, [&](const geometry_msgs::PoseStampedConstPtr& m) {
        if (!states.empty())
          cross_max = std::max(cross_max, sim::DistanceToPath(taught, m->pose.position.x, m->pose.position.y));
        ++poses;
      });
  ros_test::ChildProcess sim_node, retrace_node;
  std::vector<std::string> sim_command = {RETRACE_SIM_NODE, "_world:=" + world_file};
  sim_command.insert(sim_command.end(), sim_node_args.begin(), sim_node_args.end());
  ASSERT_TRUE(sim_node.Start(sim_command, folder_ + "/sim_node.log"));
  // As ros/launch/sim_repeat.launch wires them: the sim node's optical flow
  // feeds the ground velocity loop and the route odometer.
  ASSERT_TRUE(retrace_node.Start({RETRACE_NODE, "_route:=" + route, "_mode:=repeat", "_cruise_speed:=1.0",
                                  "_ground_velocity_topic:=ground_velocity"},
                                 folder_ + "/retrace_node.log"));
  const auto deadline = Clock::now() + std::chrono::seconds(deadline_s);
  while (Clock::now() < deadline && (states.empty() || states.back() != "finished")) {
    ros::spinOnce();
    ASSERT_TRUE(sim_node.running()) << "the sim node died; see " << folder_ << "/sim_node.log";
    ASSERT_TRUE(retrace_node.running()) << "retrace_node died; see " << folder_ << "/retrace_node.log";
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_FALSE(states.empty()) << "no status from retrace_node";
  EXPECT_EQ(states.back(), "finished") << "the repeat through ROS did not reach the end of the route; last error: "
                                       << last_error;
  EXPECT_GT(poses, 100);
  EXPECT_LT(cross_max, 1.5) << "cross-track error through ROS";
  std::cout << "ros loop: " << frames << " frames, " << dropped << " dropped, image-to-cmd_vel latency median "
            << latency_median_ms << " ms, max cross-track " << cross_max << " m\n";
  RecordProperty("latency_median_ms", std::to_string(latency_median_ms));
  EXPECT_EQ(retrace_node.Stop(), 0) << "retrace_node shuts down cleanly on SIGINT";
  sim_node.Stop();
}

TEST_F(RosGraph, TheSimulatorFliesTheShortRouteThroughRosTopics) { FlyTheShortRoute("", {}, 150); }

// 1 m/s of wind from the south-west (the in-process wind scenario's mean,
// without its gusts): the sim node flies cmd_vel through the air, and only
// the ground velocity topic lets retrace_node hold the route; without it
// the vehicle drifts off as fast as it flies.
TEST_F(RosGraph, TheShortRouteFliesInAWindOnTheGroundVelocityTopic) {
  FlyTheShortRoute("", {"_wind_east:=0.7", "_wind_north:=0.7"}, 150);
}

TEST_F(RosGraph, ARouteTaughtAt640x480FliesFromA1280x720CameraTopic) {
  // The navigator brings every frame to the route's camera size; the 16:9
  // camera has the taught camera's horizontal view (FrameFit::kMatchWidth).
  // llvmpipe renders 1280x720 at a quarter of the default's rate, and the
  // simulated clock runs slower than the wall's when a frame is late: the
  // same flight takes up to twice as long on a loaded 2-core machine.
  FlyTheShortRoute(
      "--camera-width 640 --camera-height 480",
      {"_width:=1280", "_height:=720", "_diagonal_fov:=" + std::to_string(SameHorizontalViewFov(1280, 720))}, 300);
}

TEST_F(RosGraph, ServicesAndBadInputAnswerWithMessagesNotCrashes) {
  ros_test::ChildProcess retrace_node;
  ASSERT_TRUE(retrace_node.Start(
      {RETRACE_NODE, "_route:=/nonexistent/flight.route", "_image_topic:=test/image", "_heading_topic:=test/heading",
       "_heading_type:=float64", "_altitude_topic:=test/altitude", "_altitude_type:=float64"},
      folder_ + "/retrace_node.log"));
  std::string message;
  EXPECT_FALSE(Call("retrace_node/start_repeat", &message));
  EXPECT_NE(message.find("/nonexistent/flight.route"), std::string::npos) << message;
  EXPECT_FALSE(Call("retrace_node/stop_teach", &message));
  EXPECT_NE(message.find("not teaching"), std::string::npos) << message;
  EXPECT_FALSE(Call("retrace_node/relocalize", &message));

  const std::string route = folder_ + "/taught.route";
  ros::param::set("retrace_node/route", route);
  ASSERT_TRUE(Call("retrace_node/start_teach", &message)) << message;
  EXPECT_FALSE(Call("retrace_node/start_repeat", &message)) << "not while teaching";

  std::vector<std::string> errors;
  ros::NodeHandle node;
  ros::Subscriber status =
      node.subscribe<std_msgs::String>("retrace_node/status", 100, [&](const std_msgs::StringConstPtr& m) {
        const nlohmann::json j = nlohmann::json::parse(m->data);
        if (!j.value("ok", true)) errors.push_back(j.value("message", ""));
      });
  ros::Publisher image = node.advertise<sensor_msgs::Image>("test/image", 1);
  ros::Publisher heading = node.advertise<std_msgs::Float64>("test/heading", 1);
  ros::Publisher altitude = node.advertise<std_msgs::Float64>("test/altitude", 1);
  // Teaching, but the camera is silent: the node says so (~frame_timeout, 2 s).
  for (int i = 0; i < 60; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ros::spinOnce();
  }
  bool silent_camera = false;
  for (const std::string& e : errors)
    silent_camera = silent_camera || e.find("no camera frames on /test/image") != std::string::npos;
  EXPECT_TRUE(silent_camera) << "a missing camera topic is reported";
  for (int i = 0; i < 100 && (image.getNumSubscribers() == 0 || heading.getNumSubscribers() == 0); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const sim::Vec3 start = world_.route().front();
  for (int i = 0; i < 30; ++i) {
    cv::Mat grey;
    ASSERT_TRUE(renderer_.Render({{start.x, start.y + 0.4 * i, start.z}, 0}, &grey).ok());
    // A camera mode change mid-flight: the navigator brings 320x180 frames
    // to the route's 640x360; 640x40 cannot be fitted and is refused.
    if (i >= 10 && i < 13) cv::resize(grey, grey, {320, 180});
    if (i >= 13 && i < 15) grey = grey.rowRange(160, 200).clone();
    std_msgs::Float64 h, a;
    h.data = 0;
    a.data = start.z;
    heading.publish(h);
    altitude.publish(a);
    sensor_msgs::Image frame = MessageFromGrey(grey, ros::Time::now());
    if (i == 20) frame.encoding = "weird8";
    if (i == 22) {  // a forged header: 65536 x 65536 and no pixels
      frame.height = frame.width = frame.step = 65536;
      frame.data.clear();
    }
    if (i == 24) frame.header.stamp = ros::Time(4000000000u, 0);  // a clock 90 years ahead
    image.publish(frame);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ros::spinOnce();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ros::spinOnce();
  ASSERT_TRUE(retrace_node.running()) << "bad input must not crash the node";
  bool size_error = false, encoding_error = false, forged_error = false;
  for (const std::string& e : errors) {
    EXPECT_EQ(e.find("320x180"), std::string::npos) << "a frame of the route's shape is scaled, not refused: " << e;
    size_error = size_error || e.find("640x40") != std::string::npos;
    encoding_error = encoding_error || e.find("weird8") != std::string::npos;
    forged_error = forged_error || e.find("65536x65536") != std::string::npos;
  }
  EXPECT_TRUE(size_error) << "a frame that cannot be fitted to the route's size is reported";
  EXPECT_TRUE(encoding_error) << "an unreadable encoding is reported";
  EXPECT_TRUE(forged_error) << "a header that claims more pixels than it carries is reported";
  ASSERT_TRUE(Call("retrace_node/stop_teach", &message)) << message;
  nlohmann::json inspected;
  ASSERT_TRUE(RunCli("inspect " + route + " --json", folder_, &inspected));
  EXPECT_GE(inspected["keyframes"].get<int>(), 2) << "the frames taught through ROS are in the route";
  EXPECT_EQ(retrace_node.Stop(), 0);
}

// Frames along a straight line and their telemetry, recorded as a flight would be.
void WriteFlightBag(sim::Renderer& renderer, const sim::World& world, const std::string& path) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  const sim::Vec3 start = world.route().front();
  for (int i = 0; i < 40; ++i) {
    const ros::Time t(1000 + 0.1 * i);
    cv::Mat grey;
    ASSERT_TRUE(renderer.Render({{start.x, start.y + 0.3 * i, start.z}, 0}, &grey).ok());
    sensor_msgs::Imu imu;
    imu.header.stamp = t;
    imu.orientation.w = std::cos(M_PI / 4);  // yaw 90 degrees (north) = compass 0
    imu.orientation.z = std::sin(M_PI / 4);
    sensor_msgs::Range range;
    range.header.stamp = t;
    range.range = static_cast<float>(start.z);
    // Telemetry a little before its frame, as a driver publishes it.
    bag.write("ardrone/imu", t - ros::Duration(0.01), imu);
    bag.write("sonar_height", t - ros::Duration(0.01), range);
    bag.write("ardrone/front/image_raw", t, MessageFromGrey(grey, t));
  }
}

TEST_F(RosGraph, BagImportBuildsARouteAndNamesWhatIsMissing) {
  const std::string bag = folder_ + "/flight.bag";
  WriteFlightBag(renderer_, world_, bag);
  nlohmann::json figures;
  ASSERT_TRUE(RunCli("teach --bag " + bag + " --out " + folder_ + "/bag.route --json", folder_, &figures));
  EXPECT_EQ(figures["frames"].get<int>(), 40);
  EXPECT_EQ(figures["skipped"].get<int>(), 0);
  EXPECT_GE(figures["keyframes"].get<int>(), 3);
  nlohmann::json inspected;
  ASSERT_TRUE(RunCli("inspect " + folder_ + "/bag.route --json", folder_, &inspected));
  for (const nlohmann::json& k : inspected["keyframe_list"]) {
    EXPECT_NEAR(k["heading_deg"].get<double>(), 0, 1e-6) << "IMU yaw 90 degrees read as compass north";
    EXPECT_NEAR(k["altitude_m"].get<double>(), world_.route().front().z, 1e-3);
  }
  const ::testing::AssertionResult missing =
      RunCli("teach --bag " + bag + " --heading-topic no/such/topic --out " + folder_ + "/x.route", folder_, &figures);
  ASSERT_FALSE(missing);
  EXPECT_NE(std::string(missing.message()).find("no messages on no/such/topic"), std::string::npos)
      << missing.message();
  const ::testing::AssertionResult absent =
      RunCli("teach --bag " + folder_ + "/none.bag --out " + folder_ + "/y.route", folder_, &figures);
  EXPECT_NE(std::string(absent.message()).find("no such bag file"), std::string::npos) << absent.message();
  std::ofstream(folder_ + "/garbage.bag") << "not a bag";
  const ::testing::AssertionResult garbage =
      RunCli("teach --bag " + folder_ + "/garbage.bag --out " + folder_ + "/z.route", folder_, &figures);
  EXPECT_NE(std::string(garbage.message()).find("not a ROS bag"), std::string::npos) << garbage.message();
}

}  // namespace
}  // namespace retrace
