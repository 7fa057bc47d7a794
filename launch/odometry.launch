<launch>
  <!-- Odometry: visual odometry (color/image_raw + depth/image_raw + color/camera_info -> visual_odom/odom) and the
       EKF fusing wheel odometry, IMU and VO (-> odometry/filtered + odom->base_link tf).
       use_robot_localization:=true runs robot_localization's ekf_localization_node on the same YAML instead. -->
  <arg name="robot" default="/" doc="robot namespace, e.g. ezrassor1"/>
  <arg name="wheel_odom_topic" default="wheel_odom" doc="nav_msgs/Odometry of the wheels (twist in base_link)"/>
  <arg name="imu_topic" default="imu" doc="sensor_msgs/Imu"/>
  <arg name="vo_backend" default="features" doc="features (ours) | cv_rgbd | cv_depth | cv_rgb (cv2.Odometry)"/>
  <arg name="enable_vo" default="true" doc="start the visual odometry node"/>
  <arg name="use_robot_localization" default="false" doc="use robot_localization's EKF (if installed) instead of ours"/>
  <group ns="$(arg robot)">
    <node if="$(arg enable_vo)" pkg="ezrassor_autonomy" type="visual_odometry" name="visual_odometry" output="screen">
      <rosparam command="load" file="$(find ezrassor_autonomy)/config/visual_odometry.yaml"/>
      <param name="backend" value="$(arg vo_backend)"/>
    </node>
    <node unless="$(arg use_robot_localization)" pkg="ezrassor_autonomy" type="ekf_localization"
          name="ekf_localization" output="screen">
      <rosparam command="load" file="$(find ezrassor_autonomy)/config/ekf.yaml"/>
      <param name="odom0" value="$(arg wheel_odom_topic)"/>
      <param name="imu0" value="$(arg imu_topic)"/>
    </node>
    <node if="$(arg use_robot_localization)" pkg="robot_localization" type="ekf_localization_node"
          name="ekf_localization" output="screen" clear_params="true">
      <rosparam command="load" file="$(find ezrassor_autonomy)/config/ekf.yaml"/>
      <param name="odom0" value="$(arg wheel_odom_topic)"/>
      <param name="imu0" value="$(arg imu_topic)"/>
    </node>
  </group>
</launch>
