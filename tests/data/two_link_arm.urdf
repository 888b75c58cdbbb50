<?xml version="1.0"?>
<!-- The arm of problems/two_link_pulley.yaml: two thin bars 3.5 m, 0.1 kg, mass centre at mid-length,
     inertia m a^2 / 12 = 0.10208333333333333 kg m^2 about the axes normal to the bar. -->
<robot name="two_link_arm">
  <link name="base"/>
  <link name="l1">
    <inertial>
      <origin xyz="1.75 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0" iyy="0.10208333333333333" izz="0.10208333333333333" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <link name="l2">
    <inertial>
      <origin xyz="1.75 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0" iyy="0.10208333333333333" izz="0.10208333333333333" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="shoulder" type="continuous">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="3.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="10"/>
  </joint>
</robot>
