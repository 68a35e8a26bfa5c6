<?xml version="1.0"?>
<!-- RABBIT (model/robots/rabbit.toml: Chevallereau et al. 2003) rooted at the torso, x forward,
     z up, legs straight down at the zero configuration. The transmissions list the motors in the
     built-in model's order: hips, then knees. -->
<robot name="rabbit">
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.24"/>
      <mass value="12"/>
      <inertia ixx="1.33" ixy="0" ixz="0" iyy="1.33" iyz="0" izz="0.05"/>
    </inertial>
  </link>
  <link name="left_femur">
    <inertial>
      <origin xyz="0 0 -0.11"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="left_tibia">
    <inertial>
      <origin xyz="0 0 -0.24"/>
      <mass value="3.2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="left_hip" type="revolute">
    <parent link="torso"/>
    <child link="left_femur"/>
    <origin xyz="0 0.09 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="150" velocity="10"/>
  </joint>
  <joint name="left_knee" type="revolute">
    <parent link="left_femur"/>
    <child link="left_tibia"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0" effort="150" velocity="10"/>
  </joint>
  <link name="right_femur">
    <inertial>
      <origin xyz="0 0 -0.11"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="right_tibia">
    <inertial>
      <origin xyz="0 0 -0.24"/>
      <mass value="3.2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="right_hip" type="revolute">
    <parent link="torso"/>
    <child link="right_femur"/>
    <origin xyz="0 -0.09 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="150" velocity="10"/>
  </joint>
  <joint name="right_knee" type="revolute">
    <parent link="right_femur"/>
    <child link="right_tibia"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="0" effort="150" velocity="10"/>
  </joint>
  <transmission name="left_hip_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_motor"/>
  </transmission>
  <transmission name="right_hip_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_hip_motor"/>
  </transmission>
  <transmission name="left_knee_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_knee_motor"/>
  </transmission>
  <transmission name="right_knee_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_knee_motor"/>
  </transmission>
</robot>
