<?xml version="1.0"?>
<!--
  A single rigid link turning about a vertical axis (no gravity torque), for
  closed-form checks: uniform rod, m = 1 kg, L = 1 m, centre of mass at 0.5 m,
  I about its centre of mass = m L^2 / 12, so I about the joint = 1/3 kg m^2.
  The payload frame "tool" is at the tip (L = 1 m).
-->
<robot name="single_link">
  <material name="link_orange"><color rgba="0.95 0.45 0.10 1"/></material>
  <material name="joint_dark"><color rgba="0.20 0.20 0.25 1"/></material>
  <link name="world">
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
      <material name="joint_dark"/>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.5664" upper="12.5664" effort="10" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0833333333333333" iyz="0" izz="0.0833333333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.03" length="1.0"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link1"/>
    <child link="tool"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
