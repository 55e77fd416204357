// retrace_node: teach and repeat a route from ROS topics (see
// ros/launch/*.launch and docs/ros.md).
#include <ros/ros.h>

#include "ros/src/retrace_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "retrace_node");
  ros::NodeHandle node, private_node("~");
  retrace::ros_adapter::NodeParams params;
  retrace::Status status = retrace::ros_adapter::ReadParams(private_node, &params);
  if (!status.ok()) {
    ROS_FATAL("retrace_node: %s", status.message().c_str());
    return 2;
  }
  retrace::ros_adapter::RetraceNode retrace_node(node, private_node, params);
  status = retrace_node.Start();
  // A start-up mode that cannot begin (no route file, say) is reported and
  // the node stays up, idle, for the services.
  if (!status.ok()) ROS_ERROR("retrace_node: ~mode %s: %s", params.mode.c_str(), status.message().c_str());
  ros::AsyncSpinner spinner(2);  // services never wait behind image callbacks
  spinner.start();
  ros::waitForShutdown();
  return 0;
}
