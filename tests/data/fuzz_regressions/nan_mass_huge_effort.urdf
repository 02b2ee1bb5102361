<?xml version="1.0"?>
<!--
  Two-link planar arm of the paper's Section V ("Immersion and Invariance Adaptive
  Visual Servoing of Manipulators with Uncertain Dynamics"), whose parameter values
  the paper takes from its references [14], [11]:

    m1      = 9.5 kg         mass of link 1
    L1      = 0.25 m         length of link 1 (joint1 axis to joint2 axis)
    Lc1     = 0.2 m          joint1 axis to the centre of mass of link 1
    I1      = 4.3e-3 kg m^2  inertia of link 1 about its centre of mass (z axis)
    Me      = 5.0 kg         mass of link 2 (with its end effector)
    Lce     = 0.14 m         joint2 axis to the centre of mass of link 2
    delta_e = 0              angle of that centre of mass off the link-2 line
    Ie      = 6.1e-3 kg m^2  inertia of link 2 about its centre of mass (z axis)
    L2      = 0.16 m         joint2 axis to the end-effector point
    O1, O2  = -0.20, -0.20 m base position in the workspace frame

  The arm moves in a horizontal plane: both joint axes are vertical (z) and gravity
  (along -z) does no work, as in the paper.  With these values the paper's
  a1 = I1 + m1 Lc1^2 + Ie + Me Lce^2 + Me L1^2, a2 = Ie + Me Lce^2,
  a3 = Me L1 Lce cos(delta_e), a4 = Me L1 Lce sin(delta_e) = 0.

  The paper gives only the planar (izz) inertias.  ixx and iyy are not used by the
  planar motion; they are set equal to izz so that every inertia tensor is positive
  definite and satisfies the triangle inequality.  Joint limits, effort and velocity
  limits are not in the paper: they are generous placeholders.
-->
<robot name="two_link_planar">
  <link name="world"/>

  <!-- Base at (O1, O2) = (-0.2, -0.2) in the workspace (world) frame. -->
  <joint name="base_joint" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="-0.2 -0.2 0" rpy="0 0 0"/>
  </joint>

  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1e400" velocity="10"/>
  </joint>

  <!-- m1 = 9.5 kg, centre of mass at Lc1 = 0.2 m along the link, I1 = 4.3e-3 kg m^2. -->
  <link name="link1">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="NaN"/>
      <inertia ixx="4.3e-3" ixy="0" ixz="0" iyy="4.3e-3" iyz="0" izz="4.3e-3"/>
    </inertial>
  </link>

  <!-- Elbow at L1 = 0.25 m along link 1. -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1e400" velocity="10"/>
  </joint>

  <!-- Me = 5.0 kg, centre of mass at Lce = 0.14 m on the link line (delta_e = 0),
       Ie = 6.1e-3 kg m^2. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.14 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="6.1e-3" ixy="0" ixz="0" iyy="6.1e-3" iyz="0" izz="6.1e-3"/>
    </inertial>
  </link>

  <!-- End-effector point at L2 = 0.16 m along link 2: the point y of (64)-(65). -->
  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="ee"/>
    <origin xyz="0.16 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Massless end-effector frame. -->
  <link name="ee"/>
</robot>
