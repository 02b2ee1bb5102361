<?xml version="1.0"?>
<!-- A test arm with every joint kind iivs loads, for the comparison with Pinocchio
     (tests/pinocchio_reference.rs): continuous joints (one angle here, (cos, sin) in Pinocchio),
     a revolute joint about a tilted axis (not a coordinate axis: the general rotation path), a
     prismatic joint along a tilted axis, a fixed joint merged into its parent, and a branch
     (two children of one link). Written for this project; all numbers are arbitrary but
     physical (inertias satisfy the triangle inequality). -->
<robot name="mixed_joints">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <link name="turret">
    <inertial>
      <origin xyz="0.01 -0.02 0.08" rpy="0.1 0 0.2"/>
      <mass value="2.5"/>
      <inertia ixx="0.012" ixy="0.001" ixz="-0.0005" iyy="0.010" iyz="0.0008" izz="0.008"/>
    </inertial>
  </link>
  <link name="upper">
    <inertial>
      <origin xyz="0.15 0.01 0.0" rpy="0 0.3 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.002" ixy="0.0002" ixz="0.0001" iyy="0.015" iyz="0" izz="0.014"/>
    </inertial>
  </link>
  <link name="slider">
    <inertial>
      <origin xyz="0.0 0.0 0.04" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0011" ixy="0" ixz="0" iyy="0.0012" iyz="0.0001" izz="0.0006"/>
    </inertial>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0.0 0.02 0.03" rpy="0 0 0.4"/>
      <mass value="0.6"/>
      <inertia ixx="0.0005" ixy="0.00005" ixz="0" iyy="0.0006" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="side">
    <inertial>
      <origin xyz="0 0.05 0" rpy="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0008"/>
    </inertial>
  </link>

  <!-- Continuous about z: one angle in iivs, (cos, sin) in Pinocchio. -->
  <joint name="turn" type="continuous">
    <parent link="base"/>
    <child link="turret"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <!-- Revolute about a tilted axis (normalised by the loader). -->
  <joint name="tilt" type="revolute">
    <parent link="turret"/>
    <child link="upper"/>
    <origin xyz="0.02 0 0.16" rpy="0.2 -0.1 0.3"/>
    <axis xyz="0.3 1 0.2"/>
    <limit lower="-2.0" upper="2.0" effort="50" velocity="3"/>
  </joint>
  <!-- Prismatic along a tilted axis. -->
  <joint name="extend" type="prismatic">
    <parent link="upper"/>
    <child link="slider"/>
    <origin xyz="0.3 0 0" rpy="0 1.2 0"/>
    <axis xyz="0.1 0 1"/>
    <limit lower="-0.05" upper="0.15" effort="100" velocity="0.5"/>
  </joint>
  <!-- Continuous about -y, with an offset origin. -->
  <joint name="spin" type="continuous">
    <parent link="slider"/>
    <child link="wrist"/>
    <origin xyz="0 0.01 0.08" rpy="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
  </joint>
  <!-- Fixed: merged into the wrist's body, its frame kept. -->
  <joint name="flange" type="fixed">
    <parent link="wrist"/>
    <child link="tool"/>
    <origin xyz="0 0 0.06" rpy="0 0 0.7"/>
  </joint>
  <!-- A second child of the turret: a branch. -->
  <joint name="side_arm" type="revolute">
    <parent link="turret"/>
    <child link="side"/>
    <origin xyz="0 0.05 0.12" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="2"/>
  </joint>
</robot>
