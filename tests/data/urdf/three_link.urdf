<?xml version="1.0"?>
<!-- The reference paper's three-link biped (model/robots/three_link.toml) as a lab would
     write it: rooted at the torso, x forward, z up, the hips 0.1 m either side of the torso
     (offsets along the joints' axis, which a planar model drops). The hip mass (15 kg) and
     the torso mass (10 kg, 0.5 m above the hip) make one inertial: 25 kg at 0.2 m, 1.5 kg m^2. -->
<robot name="three_link">
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.2"/>
      <mass value="25"/>
      <inertia ixx="1.5" ixy="0" ixz="0" iyy="1.5" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="left_leg">
    <inertial>
      <origin xyz="0 0 -0.5"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="right_leg">
    <inertial>
      <origin xyz="0 0 -0.5"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="left_hip" type="continuous">
    <parent link="torso"/>
    <child link="left_leg"/>
    <origin xyz="0 0.1 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="right_hip" type="continuous">
    <parent link="torso"/>
    <child link="right_leg"/>
    <origin xyz="0 -0.1 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <transmission name="left_hip_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_hip_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_hip_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
</robot>
