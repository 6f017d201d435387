<?xml version="1.0"?>
<!--
  Case 1 of Korayem, Nikoobin & Azimirad (Robotica 2009, §5.1): a two-link planar
  arm on a differentially driven base, moving in the horizontal plane.

  q = [x_f, y_f, theta_0, theta_1, theta_2] (§5.1.2): three virtual base joints
  (massless links) put the base frame at the arm's mount point F with heading
  theta_0; the base body's centre of mass lies L0 = 0.4 m behind F.

  Table I, read literally (the listed tensors are about each link's centre of
  mass, as in the kinetic energy of Eq. 35): link 1 m = 5 kg, L = 0.5 m,
  Lc = 0.25 m, I = 0.416 kg m^2; link 2 m = 3 kg, L = 0.5 m, Lc = 0.25 m,
  I = 0.0625 kg m^2.  See README ("Decisions about the paper's data").

  The paper gives no base mass or inertia; they do not enter the arm rows of
  the dynamics.  We take m_b = 20 kg and I_b = m_b (0.8^2 + 0.5^2)/12 =
  1.4833 kg m^2 (a uniform 0.8 m x 0.5 m plate centred 0.4 m behind F).
-->
<robot name="wheeled_2link">
  <material name="base_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="wheel_black"><color rgba="0.10 0.10 0.10 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.45 0.10 1"/></material>
  <material name="link_blue"><color rgba="0.15 0.40 0.85 1"/></material>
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
    <limit lower="-12.5664" upper="12.5664" effort="34.67" velocity="5.375"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.416" iyz="0" izz="0.416"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.25 0 0.02" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.025" length="0.5"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.5664" upper="12.5664" effort="12.21" velocity="5.0875"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0625" iyz="0" izz="0.0625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.25 0 0.06" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.5"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
