<!-- Teach a route: fly by hand; retrace_node records keyframes from the front camera, the IMU
     heading and the sonar height into ROUTE. Stop with
       rosservice call /retrace_node/stop_teach
     (or Ctrl-C: the node commits the last frame as the final keyframe). -->
<launch>
  <arg name="route" />
  <arg name="overwrite" default="false" />
  <arg name="image_topic" default="ardrone/front/image_raw" />
  <arg name="compressed" default="false" />
  <arg name="heading_topic" default="ardrone/imu" />
  <arg name="heading_type" default="imu" />
  <arg name="altitude_topic" default="sonar_height" />
  <arg name="altitude_type" default="range" />
  <node pkg="retrace" type="retrace_node" name="retrace_node" output="screen" required="true">
    <param name="mode" value="teach" />
    <param name="route" value="$(arg route)" />
    <param name="overwrite" value="$(arg overwrite)" />
    <param name="image_topic" value="$(arg image_topic)" />
    <param name="compressed" value="$(arg compressed)" />
    <param name="heading_topic" value="$(arg heading_topic)" />
    <param name="heading_type" value="$(arg heading_type)" />
    <param name="altitude_topic" value="$(arg altitude_topic)" />
    <param name="altitude_type" value="$(arg altitude_type)" />
  </node>
</launch>
