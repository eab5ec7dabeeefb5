<?xml version="1.0"?>
<!--
  The 2-link planar arm of Xu, Zhang, Yin, Dai (Sensors 2025), Table 1.
  m1 = 10 kg, m2 = 5 kg, l1 = 1 m, l2 = 0.5 m, lc1 = 0.5 m, lc2 = 0.25 m,
  I1 = I2 = 0.83 kg m^2 about each link's centre of mass (about the joint axis).
  Links point along +y; both joints rotate about +x, so the arm moves in the
  y-z plane, which contains Pinocchio's default gravity (0, 0, -9.81).
  q_i = 0 is horizontal and a positive q_i lifts the link: q is measured from
  the horizontal, as in the paper (G1 = (m1 lc1 + m2 l1) g cos q1 + ...).
  iyy (about the link's own long axis) is not given by the paper and does not
  enter the planar dynamics; it is set small but physically valid.
  Effort limits (the paper states none): joint1 600 N m, joint2 100 N m. The paper's
  Figure 6 shows FixTC's torques peaking at u1 = 584 N m and u2 = 50 N m in its
  section 5.1 run, so that run fits under them; and they are 3.5 x the peak
  inverse-dynamics torque |M(xd) xd'' + C xd' + G(xd)| of the nominal arm along the
  section 5.1 reference xd = [sin 3t, cos 3t] (170.1 N m, 28.2 N m): tracking the
  reference alone takes under 30 % of each. Used only where torques are clipped
  (fxst bench; the saturate option of fxst run and sweep). The velocity limits
  (100 rad/s) are not the paper's either: far above the reference's 3 rad/s.
-->
<robot name="two_link">
  <material name="link_blue"><color rgba="0.15 0.35 0.80 1.0"/></material>
  <material name="link_orange"><color rgba="0.90 0.45 0.10 1.0"/></material>
  <material name="joint_grey"><color rgba="0.30 0.30 0.30 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.1"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="600" velocity="100"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0.5 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.83" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.83"/>
    </inertial>
    <visual>
      <origin xyz="0 0.5 0" rpy="0 0 0"/>
      <geometry><box size="0.06 1.0 0.06"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 1.0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283185307" upper="6.283185307" effort="100" velocity="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0.25 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.83" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.83"/>
    </inertial>
    <visual>
      <origin xyz="0 0.25 0" rpy="0 0 0"/>
      <geometry><box size="0.05 0.5 0.05"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.05" length="0.10"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0 0.5 0" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
