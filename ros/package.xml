<?xml version="1.0"?>
<package format="2">
  <name>retrace</name>
  <version>0.1.0</version>
  <description>
    Appearance-based visual teach-and-repeat for small drones with one forward camera
    (Nguyen, Mann, Gosine, Vardy, J. Intell. Robot. Syst. 2016): retrace_node teaches a route
    from camera, heading and altitude topics and repeats it on cmd_vel; retrace_sim_node is the
    headless closed-loop simulator on the same topics.
  </description>
  <maintainer email="retrace@example.org">retrace developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Built with plain CMake against Debian's ROS 1 packages (RETRACE_ROS), not catkin. -->
  <buildtool_depend>cmake</buildtool_depend>
  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>cv_bridge</depend>
  <depend>image_transport</depend>
  <exec_depend>roslaunch</exec_depend>
  <test_depend>rostest</test_depend>

  <export>
    <build_type>cmake</build_type>
  </export>
</package>
