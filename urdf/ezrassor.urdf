<?xml version="1.0"?>
<!-- Mini-RASSOR (EZ-RASSOR) for PyBullet/ODE/robot_state_publisher. Plain URDF, primitives only.
     Geometry from the original ezrassor.xacro: body 0.628 x 0.341 x 0.226 m, 15 kg; wheels r 0.18 m at
     (+-0.20, +-0.285, 0): wheelbase 0.40 m, TRACK 0.57 m; arms 0.388 m with 1.0 m drums (r 0.184 m).
     The RGB-D camera is fixed to the body where the 2.0 drum camera looked from: 0.40 m forward,
     0.35 m above base_link (0.53 m above flat ground), pitched 15.5 deg down.
     base_link sits on the wheel axles, 0.18 m above flat ground. Arm angle 0 = arm level;
     positive = raised (both arms). -->
<robot name="ezrassor">
  <link name="base_link"/>
  <joint name="body_joint" type="fixed">
    <parent link="base_link"/>
    <child link="body"/>
    <origin xyz="0 0 0.052" rpy="0 0 0"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="15.0"/>
      <inertia ixx="0.209196" ixy="0" ixz="0" iyy="0.556825" iyz="0" izz="0.638331"/>
    </inertial>
    <visual><geometry><box size="0.628 0.341 0.226"/></geometry><material name="body_grey"><color rgba="0.75 0.75 0.72 1"/></material></visual>
    <collision><geometry><box size="0.628 0.341 0.226"/></geometry></collision>
  </link>
  <joint name="left_wheel_front_hinge" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel_front"/>
    <origin xyz="0.200 0.285 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" velocity="100"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="left_wheel_front">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0446667" ixy="0" ixz="0" iyy="0.081" iyz="0" izz="0.0446667"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry><material name="wheel_dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry></collision>
  </link>
  <joint name="left_wheel_back_hinge" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel_back"/>
    <origin xyz="-0.200 0.285 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" velocity="100"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="left_wheel_back">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0446667" ixy="0" ixz="0" iyy="0.081" iyz="0" izz="0.0446667"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry><material name="wheel_dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry></collision>
  </link>
  <joint name="right_wheel_front_hinge" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel_front"/>
    <origin xyz="0.200 -0.285 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" velocity="100"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="right_wheel_front">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0446667" ixy="0" ixz="0" iyy="0.081" iyz="0" izz="0.0446667"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry><material name="wheel_dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry></collision>
  </link>
  <joint name="right_wheel_back_hinge" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel_back"/>
    <origin xyz="-0.200 -0.285 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" velocity="100"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="right_wheel_back">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0446667" ixy="0" ixz="0" iyy="0.081" iyz="0" izz="0.0446667"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry><material name="wheel_dark"><color rgba="0.2 0.2 0.2 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.18" length="0.10"/></geometry></collision>
  </link>
  <joint name="arm_front_hinge" type="revolute">
    <parent link="base_link"/>
    <child link="arm_front"/>
    <origin xyz="0.200 0 0" rpy="0 0 0.0000000"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="1.75" effort="100" velocity="0.75"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="arm_front">
    <inertial>
      <origin xyz="0.1941 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.00370833" ixy="0" ixz="0" iyy="0.0638476" iyz="0" izz="0.0654726"/>
    </inertial>
    <visual><origin xyz="0.1941 0 0" rpy="0 0 0"/><geometry><box size="0.3882 0.08 0.05"/></geometry><material name="arm_yellow"><color rgba="0.85 0.7 0.1 1"/></material></visual>
    <collision><origin xyz="0.1941 0 0" rpy="0 0 0"/><geometry><box size="0.3882 0.08 0.05"/></geometry></collision>
  </link>
  <joint name="drum_front_hinge" type="continuous">
    <parent link="arm_front"/>
    <child link="drum_front"/>
    <origin xyz="0.388245 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" velocity="5"/>
  </joint>
  <link name="drum_front">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.458941" ixy="0" ixz="0" iyy="0.084548" iyz="0" izz="0.458941"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.1839" length="1.0"/></geometry><material name="drum_grey"><color rgba="0.6 0.6 0.6 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.1839" length="1.0"/></geometry></collision>
  </link>
  <joint name="arm_back_hinge" type="revolute">
    <parent link="base_link"/>
    <child link="arm_back"/>
    <origin xyz="-0.200 0 0" rpy="0 0 3.1415927"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.6" upper="1.75" effort="100" velocity="0.75"/>
    <dynamics damping="1.0" friction="0.0"/>
  </joint>
  <link name="arm_back">
    <inertial>
      <origin xyz="0.1941 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.00370833" ixy="0" ixz="0" iyy="0.0638476" iyz="0" izz="0.0654726"/>
    </inertial>
    <visual><origin xyz="0.1941 0 0" rpy="0 0 0"/><geometry><box size="0.3882 0.08 0.05"/></geometry><material name="arm_yellow"><color rgba="0.85 0.7 0.1 1"/></material></visual>
    <collision><origin xyz="0.1941 0 0" rpy="0 0 0"/><geometry><box size="0.3882 0.08 0.05"/></geometry></collision>
  </link>
  <joint name="drum_back_hinge" type="continuous">
    <parent link="arm_back"/>
    <child link="drum_back"/>
    <origin xyz="0.388245 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" velocity="5"/>
  </joint>
  <link name="drum_back">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.458941" ixy="0" ixz="0" iyy="0.084548" iyz="0" izz="0.458941"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.1839" length="1.0"/></geometry><material name="drum_grey"><color rgba="0.6 0.6 0.6 1"/></material></visual>
    <collision><origin xyz="0 0 0" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.1839" length="1.0"/></geometry></collision>
  </link>
  <joint name="imu_joint" type="fixed">
    <parent link="base_link"/>
    <child link="imu_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="imu_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/>
    </inertial>
  </link>
  <joint name="depth_camera_joint" type="fixed">
    <parent link="base_link"/>
    <child link="depth_camera_front"/>
    <origin xyz="0.40 0 0.35" rpy="0 0.2705260 0"/>
  </joint>
  <link name="depth_camera_front">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.66667e-06" ixy="0" ixz="0" iyy="1.66667e-06" iyz="0" izz="1.66667e-06"/>
    </inertial>
    <visual><geometry><box size="0.01 0.01 0.01"/></geometry></visual>
  </link>
  <!-- REP-103 optical convention: z forward, x right, y down. -->
  <joint name="depth_camera_optical_joint" type="fixed">
    <parent link="depth_camera_front"/>
    <child link="depth_camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963 0 -1.5707963"/>
  </joint>
  <link name="depth_camera_optical_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-07" ixy="0" ixz="0" iyy="1e-07" iyz="0" izz="1e-07"/>
    </inertial>
  </link>
</robot>
