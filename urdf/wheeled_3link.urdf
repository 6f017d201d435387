<?xml version="1.0"?>
<!--
  A three-link planar arm on the differentially driven base of Case 1
  (wheeled_2link.urdf), moving in the horizontal plane: the test robot of the
  robust maximum-payload search (issue 7).  Its links are light and its motors
  (task wheeled-3link-strong) strong relative to them, so the payload, not the
  arm, dominates the dynamics near the limit.

  q = [x_f, y_f, theta_0, theta_1, theta_2, theta_3]: the same three virtual
  base joints and base body as Case 1 (m_b = 20 kg, I_b = 1.4833 kg m^2, centre
  of mass L0 = 0.4 m behind the mount point F), then three revolute joints
  about z.  Links: uniform rods, L = 0.4 m, centre of mass 0.2 m, tensors
  about the centre of mass (m L^2 / 12): link 1 m = 4 kg, I = 0.05333 kg m^2;
  link 2 m = 3 kg, I = 0.04 kg m^2; link 3 m = 2 kg, I = 0.02667 kg m^2.
  Frame `tool` at the tip of link 3.
-->
<robot name="wheeled_3link">
  <material name="base_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="wheel_black"><color rgba="0.10 0.10 0.10 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.45 0.10 1"/></material>
  <material name="link_blue"><color rgba="0.15 0.40 0.85 1"/></material>
  <material name="link_green"><color rgba="0.20 0.70 0.30 1"/></material>
  <material name="joint_dark"><color rgba="0.20 0.20 0.25 1"/></material>

  <link name="world"/>

  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="base_x_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="10"/>
  </joint>
  <link name="base_x_link"/>

  <joint name="base_y" type="prismatic">
    <parent link="base_x_link"/>
    <child link="base_y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="10"/>
  </joint>
  <link name="base_y_link"/>

  <joint name="base_yaw" type="revolute">
    <parent link="base_y_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="1000" velocity="10"/>
  </joint>
  <link name="base">
    <inertial>
      <origin xyz="-0.4 0 0" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="0.4583" ixy="0" ixz="0" iyy="1.0667" iyz="0" izz="1.4833"/>
    </inertial>
    <visual>
      <origin xyz="-0.4 0 -0.1" rpy="0 0 0"/>
      <geometry><box size="0.8 0.5 0.15"/></geometry>
      <material name="base_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.4 0.28 -0.12" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <visual>
      <origin xyz="-0.4 -0.28 -0.12" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.1" length="0.05"/></geometry>
      <material name="wheel_black"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.5664" upper="12.5664" effort="100" velocity="20"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0533333" iyz="0" izz="0.0533333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.040" length="0.05"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0.04" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.025" length="0.4"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.5664" upper="12.5664" effort="100" velocity="20"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.05"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0.06" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.020" length="0.4"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.5664" upper="12.5664" effort="100" velocity="20"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0266667" iyz="0" izz="0.0266667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.030" length="0.05"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0.08" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.015" length="0.4"/></geometry>
      <material name="link_green"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
