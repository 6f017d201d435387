<?xml version="1.0"?>
<!--
  Case 2 of Korayem, Nikoobin & Azimirad (Robotica 2009, §5.2): a three-joint
  PUMA-like arm on a linear track, Tables II-IV.

  q = [q_1 (track), theta_1, theta_2, theta_3].  The track slides along world Y
  (the text: "translates 0.437 m along the axis Y"); joint 1 turns about the
  vertical axis with theta_1 measured from world X; the shoulder (joint 2) is
  d_1 = 0.4 m above it; joints 2 and 3 turn about the horizontal axis -Y of
  link 1, so positive theta_2, theta_3 raise the arm; a_2 = a_3 = 0.5 m.

  With this convention the final joint boundary condition
  q_nr(t_f) = [90 deg, 45 deg, -10 deg] and the track at 0.437 m put the tool
  at (0, 1.200, 1.040), as the paper states.  The initial one, q_nr(0) =
  [0, 0, 90 deg] with the track at 0, puts it at (0.5, 0, 0.9), not at the
  stated (0.5, 0, -0.1): that point needs theta_3 = -90 deg under the same
  convention, which would move the final point too.  The joint boundary
  conditions are authoritative (DESIGN.md).

  Masses (Table IV): carriage 21 kg (the text), link 1 12 kg, link 2 10 kg,
  link 3 5 kg (the "50" in the text is "5" merged with the next column's "0";
  its inertia 0.1 ~ 5 * 0.5^2 / 12).  Tensors about each link's centre of
  mass, axes as in the DH frames (x along the link).  Link 1's centre of mass
  is on the joint-1 axis (its garbled entry cannot move it off the axis
  without contradicting the zero products of inertia); its 0.2 kg m^2 is about
  the vertical axis.  The carriage's inertia is not given and does not matter
  (it only translates).
-->
<robot name="puma_track">
  <material name="rail_grey"><color rgba="0.50 0.52 0.55 1"/></material>
  <material name="carriage_dark"><color rgba="0.25 0.27 0.30 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.45 0.10 1"/></material>
  <material name="link_blue"><color rgba="0.15 0.40 0.85 1"/></material>
  <material name="link_green"><color rgba="0.20 0.70 0.35 1"/></material>

  <link name="world">
    <visual>
      <origin xyz="0 0.4 -0.06" rpy="0 0 0"/>
      <geometry><box size="0.12 1.4 0.04"/></geometry>
      <material name="rail_grey"/>
    </visual>
  </link>

  <joint name="track" type="prismatic">
    <parent link="world"/>
    <child link="carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="40.62" velocity="6.6"/>
  </joint>
  <link name="carriage">
    <inertial>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <mass value="21.0"/>
      <inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.04"/></geometry>
      <material name="carriage_dark"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="carriage"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.5664" upper="12.5664" effort="10" velocity="5.71"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="12.0"/>
      <!-- Table IV gives izz only. Link 1 turns about the vertical alone (the track
           only translates it), so ixx and iyy never enter the dynamics; they are
           set to izz / 2 (a disc about z) so the tensor is a rigid body's. -->
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.4"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-12.5664" upper="12.5664" effort="30" velocity="6.41"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.06" length="0.14"/></geometry>
      <material name="carriage_dark"/>
    </visual>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.04" length="0.5"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-12.5664" upper="12.5664" effort="6.67" velocity="4.6"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="carriage_dark"/>
    </visual>
    <visual>
      <origin xyz="0.25 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.03" length="0.5"/></geometry>
      <material name="link_green"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
