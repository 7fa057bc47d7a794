<launch>
  <!-- A small real part of the stack for the master-restart test (tests/reliability/test_master_restart_ros.py):
       the simulator on the flat world without a camera, robot_state_publisher (description.launch) and cmd_switch.
       The test starts its own rosmaster first (roslaunch then starts none and does not own it), kills it and
       starts a new one on the same port. -->
  <include file="$(find ezrassor_autonomy)/launch/sim.launch">
    <arg name="world" value="flat"/>
    <arg name="camera_rate" value="0.0"/>
    <arg name="real_time_factor" value="1.0"/>
  </include>
  <group ns="ezrassor">
    <include file="$(find ezrassor_autonomy)/launch/teleop.launch">
      <arg name="joystick" value="false"/>
      <arg name="routines" value="false"/>
    </include>
  </group>
</launch>
