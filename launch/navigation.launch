<launch>
  <!-- WedgeBug navigation alone: obstacle_detection/combined + imu + tf (planning_frame -> base_link) ->
       cmd_vel, navigation/status, action navigate_to_goal, goals also from /move_base_simple/goal.
       robot: namespace of the rover; planning_frame: map when absolute localization runs, odom otherwise. -->
  <arg name="robot" default="/" doc="robot namespace, e.g. ezrassor1"/>
  <arg name="planning_frame" default="odom" doc="map (absolute localization running) or odom"/>
  <arg name="max_linear_velocity" default="0.5" doc="m/s"/>
  <arg name="max_angular_velocity" default="0.6" doc="rad/s"/>
  <arg name="cmd_vel_topic" default="cmd_vel" doc="velocity command output"/>
  <group ns="$(arg robot)">
    <node pkg="ezrassor_autonomy" type="navigation" name="navigation" output="screen">
      <rosparam command="load" file="$(find ezrassor_autonomy)/config/navigation.yaml"/>
      <param name="planning_frame" value="$(arg planning_frame)"/>
      <param name="max_linear_velocity" value="$(arg max_linear_velocity)"/>
      <param name="max_angular_velocity" value="$(arg max_angular_velocity)"/>
      <param name="cmd_vel_topic" value="$(arg cmd_vel_topic)"/>
    </node>
  </group>
</launch>
