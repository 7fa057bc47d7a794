<launch>
  <!-- The Mini-RASSOR model on the parameter server and its tf tree from robot_state_publisher (ours, rospy:
       ezrassor_autonomy/robot_model/node.py; it re-registers with a restarted master and listens on ROS_IP only).
       tf_prefix-free: with several rovers, include this inside a <group ns="..."> and set frame_prefix. -->
  <arg name="frame_prefix" default=""   doc="prefix for every URDF frame (e.g. ezrassor1/) when several rovers share tf"/>
  <arg name="publish_frequency" default="30.0" doc="Hz for the moving joints' transforms"/>
  <param name="robot_description" textfile="$(find ezrassor_autonomy)/urdf/ezrassor.urdf"/>
  <node pkg="ezrassor_autonomy" type="robot_state_publisher" name="robot_state_publisher" respawn="true"
        respawn_delay="1">
    <param name="publish_frequency" value="$(arg publish_frequency)"/>
    <param name="tf_prefix" value="$(arg frame_prefix)"/>
  </node>
</launch>
