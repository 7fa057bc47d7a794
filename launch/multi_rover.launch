<launch>
  <!-- Autonomy for two rovers on one ROS master (real rovers, each publishing its own sensors in its namespace).
       Each rover's tf goes to <ns>/tf and <ns>/tf_static (isolate_tf), so identical frame names (base_link, odom,
       map) never clash; point rviz at one rover with: rviz __ns:=ezrassor1 /tf:=/ezrassor1/tf /tf_static:=/ezrassor1/tf_static
       The PyBullet simulator runs one rover per master (its /clock is global), so this file starts no simulator. -->
  <arg name="rover1" default="ezrassor1"/>
  <arg name="rover2" default="ezrassor2"/>
  <arg name="visual_odometry" default="true"/>
  <include file="$(find ezrassor_autonomy)/launch/autonomy.launch">
    <arg name="ns" value="$(arg rover1)"/>
    <arg name="isolate_tf" value="true"/>
    <arg name="visual_odometry" value="$(arg visual_odometry)"/>
  </include>
  <include file="$(find ezrassor_autonomy)/launch/autonomy.launch">
    <arg name="ns" value="$(arg rover2)"/>
    <arg name="isolate_tf" value="true"/>
    <arg name="visual_odometry" value="$(arg visual_odometry)"/>
  </include>
</launch>
