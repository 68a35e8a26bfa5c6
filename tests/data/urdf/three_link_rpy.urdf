<?xml version="1.0"?>
<!-- three_link.urdf with rotated frames, the same robot: the left hip's frame is pitched by
     0.7 rad about the axis, the right hip's rolled by pi (so that its axis points along -y
     in the world and its angle turns the other way), and the torso's inertial frame rolled by
     pi/2 (so that the moment about the world's y is the tensor's izz). Points and inertials
     are written in the rotated frames. -->
<robot name="three_link">
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.2" rpy="1.5707963267948966 0 0"/>
      <mass value="25"/>
      <inertia ixx="1.5" ixy="0.001" ixz="0" iyy="0.01" iyz="0" izz="1.5"/>
    </inertial>
  </link>
  <link name="left_leg">
    <inertial>
      <origin xyz="0.3221088436188455 0 -0.38242109364224425"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="right_leg">
    <inertial>
      <origin xyz="0 0 0.5"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="left_hip" type="continuous">
    <parent link="torso"/>
    <child link="left_leg"/>
    <origin xyz="0 0.1 0" rpy="0 0.7 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="right_hip" type="continuous">
    <parent link="torso"/>
    <child link="right_leg"/>
    <origin xyz="0 -0.1 0" rpy="3.141592653589793 0 0"/>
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
