<launch>
  <!-- Obstacle detection alone: depth/image_raw + depth/camera_info (+ imu) -> obstacle_detection/{combined,hike,slope}.
       robot: namespace of the rover (topics and the node live in it); frame names stay as configured. -->
  <arg name="robot" default="/" doc="robot namespace, e.g. ezrassor1"/>
  <arg name="max_obstacle_angle" default="45.0" doc="deg, steepest climbable incline (max_angle)"/>
  <arg name="max_obstacle_dist" default="4.0" doc="m, holes reported only this near (the planner's move distance)"/>
  <arg name="min_hole_diameter" default="3.0" doc="m, the original's hike gap"/>
  <arg name="attitude_source" default="imu" doc="imu, tf or none"/>
  <arg name="use_pointcloud" default="false" doc="read depth/points instead of depth/image_raw"/>
  <arg name="output_frame" default="depth_camera_level" doc="frame of the scans (levelled, at the camera)"/>
  <group ns="$(arg robot)">
    <node pkg="ezrassor_autonomy" type="obstacle_detection" name="obstacle_detection" output="screen">
      <rosparam command="load" file="$(find ezrassor_autonomy)/config/obstacle_detection.yaml"/>
      <param name="max_angle" value="$(arg max_obstacle_angle)"/>
      <param name="max_obstacle_dist" value="$(arg max_obstacle_dist)"/>
      <param name="min_hole_diameter" value="$(arg min_hole_diameter)"/>
      <param name="attitude_source" value="$(arg attitude_source)"/>
      <param name="use_pointcloud" value="$(arg use_pointcloud)"/>
      <param name="output_frame" value="$(arg output_frame)"/>
    </node>
  </group>
</launch>
