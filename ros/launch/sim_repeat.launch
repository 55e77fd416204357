<!-- The simulator on ROS topics and retrace_node repeating a route taught with
     `retrace sim teach` (its route file is OUT/route.db). The whole loop runs through
     real topics: camera, IMU, sonar in; cmd_vel out. -->
<launch>
  <arg name="route" />
  <arg name="world" default="" />
  <node pkg="retrace" type="retrace_sim_node" name="retrace_sim_node" output="screen" required="true">
    <param name="world" value="$(arg world)" />
  </node>
  <node pkg="retrace" type="retrace_node" name="retrace_node" output="screen" required="true">
    <param name="mode" value="repeat" />
    <param name="route" value="$(arg route)" />
    <param name="cruise_speed" value="1.0" />
  </node>
</launch>
