<?xml version="1.0"?>
<!--
  SR-402DD(s) two-link direct-drive arm (Tokyo Electronic Systems Corp.), moving in the horizontal
  xy plane: the reference arm of Yamawaki & Yashima (AIM 2008), eq. (11)-(12).

  Joints turn about +z and gravity acts along -z, so the generalised gravity g(q) is zero.
  Link lengths l1 = l2 = 0.2 m are not printed in the paper; they are sfcore's choice
  (see README, "The reference arm").

  Deriving the inertial values from eq. (11). For a planar two-link arm with link masses m1, m2,
  centres of mass at lc1, lc2 along each link and central inertias I1, I2 about z,

      M11 = I1 + m1 lc1^2 + I2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2)
      M12 = I2 + m2 (lc2^2 + l1 lc2 cos q2)
      M22 = I2 + m2 lc2^2
      h   = m2 l1 lc2 sin q2 [ -2 dq1 dq2 - dq2^2 ,  dq1^2 ]

  Matching eq. (11) term by term:

      m2 l1 lc2              = 0.0414  kg m^2  ->  m2 lc2 = 0.207 kg m   (l1 = 0.2 m)
      I2 + m2 lc2^2          = 0.0758  kg m^2
      I1 + m1 lc1^2 + m2 l1^2 = 1.151 - 0.0758 = 1.0752 kg m^2

  and eq. (12) then follows with the same m2 l1 lc2 = 0.0414 (0.0828 = 2 x 0.0414).
  Our choice of the free parameters: lc2 = 0.1 m, so m2 = 2.07 kg and
  I2 = 0.0758 - 2.07 x 0.1^2 = 0.0551 kg m^2; lc1 = 0.1 m and m1 = 5.0 kg, so
  I1 = 1.0752 - 2.07 x 0.2^2 - 5.0 x 0.1^2 = 1.0752 - 0.0828 - 0.05 = 0.9424 kg m^2
  (it lumps the large rotor of the direct-drive motor of joint 2 carried by link 1).
  The x and y central moments do not enter the planar dynamics; they are set equal to the z
  moment so that each tensor is positive definite and satisfies the triangle inequality.

  tests/test_model.py checks CRBA against eq. (11) and RNEA against eq. (12) at random states.

  Limits. The paper gives none; effort (200 and 50 N m) and velocity are sfcore's assumptions of a
  direct-drive motor's order. The velocity was 10 rad/s, but the paper's planned motion, which the
  real arm ran 50 times (section V), peaks at 10.9 rad/s, and its time-matched line at 13.7: the
  arm is faster than that, so the limit is 20 rad/s (what sfcore's tables flag a plan against).
-->
<robot name="sr402dd">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link_blue"><color rgba="0.20 0.40 0.75 1"/></material>
  <material name="link_orange"><color rgba="0.90 0.55 0.15 1"/></material>
  <material name="bat_white"><color rgba="0.95 0.95 0.95 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="20"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.9424" ixy="0" ixz="0" iyy="0.9424" iyz="0" izz="0.9424"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.012" length="0.2"/></geometry>
      <material name="link_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.04"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="50" velocity="20"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.07"/>
      <inertia ixx="0.0551" ixy="0" ixz="0" iyy="0.0551" iyz="0" izz="0.0551"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.010" length="0.2"/></geometry>
      <material name="link_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.022" length="0.035"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <!-- The bat: a cylinder of diameter D_b = 6 mm at the end of link 2, axis along z. -->
  <joint name="bat_joint" type="fixed">
    <parent link="link2"/>
    <child link="bat"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>

  <link name="bat">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.003" length="0.06"/></geometry>
      <material name="bat_white"/>
    </visual>
  </link>
</robot>
