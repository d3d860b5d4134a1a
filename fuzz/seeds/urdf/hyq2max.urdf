<?xml version="1.0"?>
<!-- HyQ2Max (IIT), written for hyq-gpu from the published figures: C. Semini et al., "Design overview of the
     hydraulic quadruped robots HyQ2Max and HyQ2Centaur", SICFP 2015, and IIT's description of the robot.
     Frames: x forward, y left, z up. Joint frames follow IIT's convention (each joint rotates about its z axis),
     so the published COM offsets and inertias apply as given. KFE limits are the corrected published range.
     Collision: spheres on the feet, knees, mid-thigh, mid-shin and five on the trunk, as in the authors' ODE model;
     the trunk spheres sit at its four ends (x +-0.5, y +-0.045) and centre, so the trunk rests flat on its belly or side.
     Visual: boxes, cylinders and spheres, for the replay. -->
<robot name="hyq2max">
  <material name="trunk_grey"><color rgba="0.82 0.82 0.80 1"/></material>
  <material name="leg_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="hip_black"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="foot_black"><color rgba="0.05 0.05 0.05 1"/></material>
  <link name="trunk">
    <inertial>
      <origin xyz="0.060663 0.000598 -0.007592" rpy="0 0 0"/>
      <mass value="39.71"/>
      <inertia ixx="0.3020795" ixy="-0.0050854" ixz="0.0046576" iyy="4.751448" iyz="-0.0017613" izz="4.82415"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.22 0.29 0.30"/></geometry>
      <material name="trunk_grey"/>
    </visual>
    <collision name="trunk_0">
      <origin xyz="0.5 0.045 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
    <collision name="trunk_1">
      <origin xyz="0.5 -0.045 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
    <collision name="trunk_2">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
    <collision name="trunk_3">
      <origin xyz="-0.5 0.045 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
    <collision name="trunk_4">
      <origin xyz="-0.5 -0.045 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
  </link>
  <joint name="lf_haa_joint" type="revolute">
    <origin xyz="0.4435 0.097 0" rpy="3.141592654 1.570796327 0"/>
    <parent link="trunk"/>
    <child link="lf_hipassembly"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-0.698" upper="0.698" effort="120" velocity="12"/>
  </joint>
  <link name="lf_hipassembly">
    <inertial>
      <origin xyz="-0.000605 -0.001346 0.000196" rpy="0 0 0"/>
      <mass value="3.54"/>
      <inertia ixx="0.007379" ixy="-5.3e-05" ixz="1.7e-05" iyy="0.004284" iyz="3e-05" izz="0.00709"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.046 0" rpy="0 -1.570796327 -1.570796327"/>
      <geometry><cylinder radius="0.0444" length="0.117"/></geometry>
      <material name="hip_black"/>
    </visual>
  </link>
  <joint name="lf_hfe_joint" type="revolute">
    <origin xyz="0 -0.117 0" rpy="1.570796327 0 0"/>
    <parent link="lf_hipassembly"/>
    <child link="lf_upperleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-2.356" upper="2.356" effort="245" velocity="12"/>
  </joint>
  <link name="lf_upperleg">
    <inertial>
      <origin xyz="0.144296 -0.002071 -0.005094" rpy="0 0 0"/>
      <mass value="4.95"/>
      <inertia ixx="0.010196" ixy="-0.00232" ixz="-0.000141" iyy="0.204183" iyz="3.4e-05" izz="0.207532"/>
    </inertial>
    <visual>
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.08 0.07"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <collision name="mid_thigh">
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="lf_kfe_joint" type="revolute">
    <origin xyz="0.36 0 0" rpy="0 0 0"/>
    <parent link="lf_upperleg"/>
    <child link="lf_lowerleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-2.9147" upper="-0.0349" effort="250" velocity="12"/>
  </joint>
  <link name="lf_lowerleg">
    <inertial>
      <origin xyz="0.109015 0.042147 0.000219" rpy="0 0 0"/>
      <mass value="1.71"/>
      <inertia ixx="0.006848" ixy="0.011981" ixz="8e-06" iyy="0.055957" iyz="1.2e-05" izz="0.059397"/>
    </inertial>
    <visual>
      <origin xyz="0.19 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.025" length="0.38"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
      <material name="hip_black"/>
    </visual>
    <collision name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
    </collision>
    <collision name="mid_shin">
      <origin xyz="0.19 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="lf_foot_joint" type="fixed">
    <origin xyz="0.38 0 0" rpy="1.570796327 0 -1.570796327"/>
    <parent link="lf_lowerleg"/>
    <child link="lf_foot"/>
  </joint>
  <link name="lf_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
    </collision>
  </link>
  <joint name="rf_haa_joint" type="revolute">
    <origin xyz="0.4435 -0.097 0" rpy="0 1.570796327 0"/>
    <parent link="trunk"/>
    <child link="rf_hipassembly"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-0.698" upper="0.698" effort="120" velocity="12"/>
  </joint>
  <link name="rf_hipassembly">
    <inertial>
      <origin xyz="-0.000605 -0.001346 0.000196" rpy="0 0 0"/>
      <mass value="3.54"/>
      <inertia ixx="0.007379" ixy="-5.3e-05" ixz="1.7e-05" iyy="0.004284" iyz="3e-05" izz="0.00709"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.046 0" rpy="0 -1.570796327 -1.570796327"/>
      <geometry><cylinder radius="0.0444" length="0.117"/></geometry>
      <material name="hip_black"/>
    </visual>
  </link>
  <joint name="rf_hfe_joint" type="revolute">
    <origin xyz="0 -0.117 0" rpy="-1.570796327 0 0"/>
    <parent link="rf_hipassembly"/>
    <child link="rf_upperleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-2.356" upper="2.356" effort="245" velocity="12"/>
  </joint>
  <link name="rf_upperleg">
    <inertial>
      <origin xyz="0.144296 -0.002071 0.005094" rpy="0 0 0"/>
      <mass value="4.95"/>
      <inertia ixx="0.010196" ixy="-0.00232" ixz="0.000141" iyy="0.204183" iyz="-3.4e-05" izz="0.207532"/>
    </inertial>
    <visual>
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.08 0.07"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <collision name="mid_thigh">
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="rf_kfe_joint" type="revolute">
    <origin xyz="0.36 0 0" rpy="0 0 0"/>
    <parent link="rf_upperleg"/>
    <child link="rf_lowerleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-2.9147" upper="-0.0349" effort="250" velocity="12"/>
  </joint>
  <link name="rf_lowerleg">
    <inertial>
      <origin xyz="0.109015 0.042147 0.000219" rpy="0 0 0"/>
      <mass value="1.71"/>
      <inertia ixx="0.006848" ixy="0.011981" ixz="8e-06" iyy="0.055957" iyz="1.2e-05" izz="0.059397"/>
    </inertial>
    <visual>
      <origin xyz="0.19 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.025" length="0.38"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
      <material name="hip_black"/>
    </visual>
    <collision name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
    </collision>
    <collision name="mid_shin">
      <origin xyz="0.19 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="rf_foot_joint" type="fixed">
    <origin xyz="0.38 0 0" rpy="1.570796327 0 -1.570796327"/>
    <parent link="rf_lowerleg"/>
    <child link="rf_foot"/>
  </joint>
  <link name="rf_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
    </collision>
  </link>
  <joint name="lh_haa_joint" type="revolute">
    <origin xyz="-0.4435 0.097 0" rpy="3.141592654 1.570796327 0"/>
    <parent link="trunk"/>
    <child link="lh_hipassembly"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-0.698" upper="0.698" effort="120" velocity="12"/>
  </joint>
  <link name="lh_hipassembly">
    <inertial>
      <origin xyz="-0.000605 -0.001346 0.000196" rpy="0 0 0"/>
      <mass value="3.54"/>
      <inertia ixx="0.007379" ixy="-5.3e-05" ixz="1.7e-05" iyy="0.004284" iyz="3e-05" izz="0.00709"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.046 0" rpy="0 -1.570796327 -1.570796327"/>
      <geometry><cylinder radius="0.0444" length="0.117"/></geometry>
      <material name="hip_black"/>
    </visual>
  </link>
  <joint name="lh_hfe_joint" type="revolute">
    <origin xyz="0 -0.117 0" rpy="1.570796327 0 0"/>
    <parent link="lh_hipassembly"/>
    <child link="lh_upperleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-2.356" upper="2.356" effort="245" velocity="12"/>
  </joint>
  <link name="lh_upperleg">
    <inertial>
      <origin xyz="0.144296 0.002071 -0.005094" rpy="0 0 0"/>
      <mass value="4.95"/>
      <inertia ixx="0.010196" ixy="0.00232" ixz="-0.000141" iyy="0.204183" iyz="-3.4e-05" izz="0.207532"/>
    </inertial>
    <visual>
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.08 0.07"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <collision name="mid_thigh">
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="lh_kfe_joint" type="revolute">
    <origin xyz="0.36 0 0" rpy="0 0 0"/>
    <parent link="lh_upperleg"/>
    <child link="lh_lowerleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="0.0349" upper="2.9147" effort="250" velocity="12"/>
  </joint>
  <link name="lh_lowerleg">
    <inertial>
      <origin xyz="0.109015 -0.042147 -0.000219" rpy="0 0 0"/>
      <mass value="1.71"/>
      <inertia ixx="0.006848" ixy="-0.011981" ixz="-8e-06" iyy="0.055957" iyz="1.2e-05" izz="0.059397"/>
    </inertial>
    <visual>
      <origin xyz="0.19 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.025" length="0.38"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
      <material name="hip_black"/>
    </visual>
    <collision name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
    </collision>
    <collision name="mid_shin">
      <origin xyz="0.19 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="lh_foot_joint" type="fixed">
    <origin xyz="0.38 0 0" rpy="1.570796327 0 -1.570796327"/>
    <parent link="lh_lowerleg"/>
    <child link="lh_foot"/>
  </joint>
  <link name="lh_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
    </collision>
  </link>
  <joint name="rh_haa_joint" type="revolute">
    <origin xyz="-0.4435 -0.097 0" rpy="0 1.570796327 0"/>
    <parent link="trunk"/>
    <child link="rh_hipassembly"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-0.698" upper="0.698" effort="120" velocity="12"/>
  </joint>
  <link name="rh_hipassembly">
    <inertial>
      <origin xyz="-0.000605 -0.001346 0.000196" rpy="0 0 0"/>
      <mass value="3.54"/>
      <inertia ixx="0.007379" ixy="-5.3e-05" ixz="1.7e-05" iyy="0.004284" iyz="3e-05" izz="0.00709"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.046 0" rpy="0 -1.570796327 -1.570796327"/>
      <geometry><cylinder radius="0.0444" length="0.117"/></geometry>
      <material name="hip_black"/>
    </visual>
  </link>
  <joint name="rh_hfe_joint" type="revolute">
    <origin xyz="0 -0.117 0" rpy="-1.570796327 0 0"/>
    <parent link="rh_hipassembly"/>
    <child link="rh_upperleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="-2.356" upper="2.356" effort="245" velocity="12"/>
  </joint>
  <link name="rh_upperleg">
    <inertial>
      <origin xyz="0.144296 0.002071 0.005094" rpy="0 0 0"/>
      <mass value="4.95"/>
      <inertia ixx="0.010196" ixy="0.00232" ixz="0.000141" iyy="0.204183" iyz="3.4e-05" izz="0.207532"/>
    </inertial>
    <visual>
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><box size="0.40 0.08 0.07"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <collision name="mid_thigh">
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="rh_kfe_joint" type="revolute">
    <origin xyz="0.36 0 0" rpy="0 0 0"/>
    <parent link="rh_upperleg"/>
    <child link="rh_lowerleg"/>
    <axis xyz="0 0 1"/>
    <dynamics damping="0.1" friction="0"/>
    <limit lower="0.0349" upper="2.9147" effort="250" velocity="12"/>
  </joint>
  <link name="rh_lowerleg">
    <inertial>
      <origin xyz="0.109015 -0.042147 -0.000219" rpy="0 0 0"/>
      <mass value="1.71"/>
      <inertia ixx="0.006848" ixy="-0.011981" ixz="-8e-06" iyy="0.055957" iyz="1.2e-05" izz="0.059397"/>
    </inertial>
    <visual>
      <origin xyz="0.19 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.025" length="0.38"/></geometry>
      <material name="leg_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
      <material name="hip_black"/>
    </visual>
    <collision name="knee">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0286"/></geometry>
    </collision>
    <collision name="mid_shin">
      <origin xyz="0.19 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0364"/></geometry>
    </collision>
  </link>
  <joint name="rh_foot_joint" type="fixed">
    <origin xyz="0.38 0 0" rpy="1.570796327 0 -1.570796327"/>
    <parent link="rh_lowerleg"/>
    <child link="rh_foot"/>
  </joint>
  <link name="rh_foot">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
      <material name="foot_black"/>
    </visual>
    <collision name="foot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02175"/></geometry>
    </collision>
  </link>
</robot>
