<!-- The simulator on ROS topics and retrace_node repeating a route taught with
     `retrace sim teach` (its route file is OUT/route.db). The whole loop runs through
     real topics: camera, IMU, sonar and the optical flow's ground velocity in; cmd_vel out.
     wind_east / wind_north (m/s) blow the simulated vehicle off its commands. -->
<launch>
  <arg name="route" />
  <arg name="world" default="" />
  <arg name="wind_east" default="0" />
  <arg name="wind_north" default="0" />
  <node pkg="retrace" type="retrace_sim_node" name="retrace_sim_node" output="screen" required="true">
    <param name="world" value="$(arg world)" />
    <param name="wind_east" value="$(arg wind_east)" />
    <param name="wind_north" value="$(arg wind_north)" />
  </node>
  <node pkg="retrace" type="retrace_node" name="retrace_node" output="screen" required="true">
    <param name="mode" value="repeat" />
    <param name="route" value="$(arg route)" />
    <param name="cruise_speed" value="1.0" />
    <param name="ground_velocity_topic" value="ground_velocity" />
  </node>
</launch>
