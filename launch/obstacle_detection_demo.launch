<launch>
  <!-- Like the original's obstacle_detection_demo: the rover drives past a box (left) and a hole (right) in box_hole
       with the full stack; add rviz:=true on a machine with a display to watch the scan.
       roslaunch ezrassor_autonomy obstacle_detection_demo.launch -->
  <arg name="rviz" default="false" doc="open rviz with rviz/ezrassor.rviz (needs a display)"/>
  <arg name="ns" default="ezrassor1"/>
  <include file="$(find ezrassor_autonomy)/launch/mission.launch">
    <arg name="ns" value="$(arg ns)"/>
    <arg name="world" value="box_hole"/>
    <arg name="spawn_x" value="0.0"/>
    <arg name="spawn_y" value="0.0"/>
    <arg name="spawn_yaw" value="0.0"/>
    <arg name="goal_x" value="7.5"/>
    <arg name="goal_y" value="0.0"/>
  </include>
  <node if="$(arg rviz)" ns="$(arg ns)" pkg="rviz" type="rviz" name="rviz" args="-d $(find ezrassor_autonomy)/rviz/ezrassor.rviz"/>
</launch>
