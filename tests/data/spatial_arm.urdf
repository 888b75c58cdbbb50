<?xml version="1.0"?>
<!-- A branched spatial arm for tests/test_urdf.py: tilted axes, rpy joint origins, inertial origins
     with rpy, full inertia tensors, a fixed joint and a continuous one. -->
<robot name="spatial_arm">
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="3.0"/><inertia ixx="0.02" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="upper">
    <inertial>
      <origin xyz="0.12 0.01 -0.02" rpy="0.3 -0.2 0.5"/>
      <mass value="1.4"/>
      <inertia ixx="0.011" iyy="0.025" izz="0.021" ixy="0.0012" ixz="-0.0008" iyz="0.0015"/>
    </inertial>
  </link>
  <link name="fore">
    <inertial>
      <origin xyz="0.1 -0.015 0.01" rpy="-0.4 0.1 1.2"/>
      <mass value="0.9"/>
      <inertia ixx="0.004" iyy="0.012" izz="0.010" ixy="-0.0007" ixz="0.0004" iyz="0.0009"/>
    </inertial>
  </link>
  <link name="bracket">
    <inertial><origin xyz="0.02 0.03 0" rpy="0 0 0.7"/><mass value="0.3"/><inertia ixx="0.0004" iyy="0.0006" izz="0.0007" ixy="0.00005" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0.03 0.0 0.04" rpy="0.9 0.2 -0.3"/>
      <mass value="0.5"/>
      <inertia ixx="0.0015" iyy="0.0011" izz="0.0009" ixy="0.0001" ixz="-0.0002" iyz="0.00015"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.1 0.2 -0.3"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2" upper="2" effort="50" velocity="5"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0.25 0.02 -0.01" rpy="-0.5 0.3 0.8"/>
    <axis xyz="1 1 0"/>
  </joint>
  <joint name="mount" type="fixed">
    <parent link="upper"/><child link="bracket"/>
    <origin xyz="0.1 0.05 0.03" rpy="1.0 -0.4 0.2"/>
  </joint>
  <joint name="twist" type="revolute">
    <parent link="bracket"/><child link="hand"/>
    <origin xyz="0.04 0.0 0.02" rpy="0 0.7 0"/>
    <axis xyz="0.2 -0.3 1.0"/>
    <limit lower="-1" upper="1" effort="10" velocity="5"/>
  </joint>
</robot>
