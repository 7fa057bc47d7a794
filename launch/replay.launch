<launch>
  <!-- Look at a recorded run offline: roslaunch ezrassor_autonomy replay.launch bag:=/path/to/mission.bag
       (needs a display; under ssh use xvfb-run or X forwarding). Sim time comes from the bag's /clock. -->
  <arg name="bag" doc="bag recorded by record.launch / make demo"/>
  <arg name="ns" default="ezrassor1" doc="robot namespace the bag was recorded with"/>
  <arg name="rate" default="1.0" doc="playback speed factor"/>
  <arg name="rviz" default="true"/>
  <param name="use_sim_time" value="true"/>
  <group ns="$(arg ns)">
    <param name="robot_description" textfile="$(find ezrassor_autonomy)/urdf/ezrassor.urdf"/>
    <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find ezrassor_autonomy)/rviz/ezrassor.rviz"/>
  </group>
  <node pkg="rosbag" type="play" name="play" args="--clock -d 2 -r $(arg rate) $(arg bag)" required="true"/>
</launch>
