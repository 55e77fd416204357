<!-- Repeat a taught route: retrace_node localizes over the whole route on the first frame, then
     steers by the funnel lane and publishes cmd_vel. Status (JSON) on /retrace_node/status,
     matches drawn on /retrace_node/debug_image. -->
<launch>
  <arg name="route" />
  <arg name="cruise_speed" default="0.6" />
  <arg name="image_topic" default="ardrone/front/image_raw" />
  <arg name="compressed" default="false" />
  <arg name="heading_topic" default="ardrone/imu" />
  <arg name="heading_type" default="imu" />
  <arg name="altitude_topic" default="sonar_height" />
  <arg name="altitude_type" default="range" />
  <arg name="cmd_vel_topic" default="cmd_vel" />
  <node pkg="retrace" type="retrace_node" name="retrace_node" output="screen" required="true">
    <param name="mode" value="repeat" />
    <param name="route" value="$(arg route)" />
    <param name="cruise_speed" value="$(arg cruise_speed)" />
    <param name="image_topic" value="$(arg image_topic)" />
    <param name="compressed" value="$(arg compressed)" />
    <param name="heading_topic" value="$(arg heading_topic)" />
    <param name="heading_type" value="$(arg heading_type)" />
    <param name="altitude_topic" value="$(arg altitude_topic)" />
    <param name="altitude_type" value="$(arg altitude_type)" />
    <param name="cmd_vel_topic" value="$(arg cmd_vel_topic)" />
  </node>
</launch>
