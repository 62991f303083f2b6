<?xml version="1.0"?>
<!--
  KUKA LWR 4+ (7-DOF lightweight arm), pure URDF: no xacro, no meshes.

  KINEMATICS: standard (distal) Denavit-Hartenberg parameters of the LWR 4+,
  T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), all a_i = 0, no theta offsets:

      i   alpha_i   d_i [m]   joint range [deg]   max torque [N m]   max speed [deg/s]
      1    +pi/2    0.3105        +-170                176                110
      2    -pi/2    0             +-120                176                110
      3    -pi/2    0.4           +-170                100                128
      4    +pi/2    0             +-120                100                128
      5    +pi/2    0.39          +-170                100                204
      6    -pi/2    0             +-120                 38                184
      7     0       0.078         +-170                 38                184

  Sources: the DH table is the one of A. De Luca's exercise "Denavit-Hartenberg
  frames for the KUKA LWR 4" (diag.uniroma1.it, 09_Exercise_DH_KukaLWR4), also used by
  the Robotics Toolbox (alpha = +pi/2, -pi/2, -pi/2, +pi/2, +pi/2, -pi/2, 0), with the
  base-to-shoulder height d1 = 0.3105 m and the flange distance d7 = 0.078 m of the
  public kuka-lwr URDFs (CentroEPiaggio/kuka-lwr: 0.11 + 0.2005; kuka-isir/rtt_lwr:
  0.102 + 0.2085). Signs checked against those URDFs: with these twists the joint axes
  at q = 0 are, in the base frame, +z, -y, +z, +y, +z, -y, +z, exactly the axes of the
  CentroEPiaggio / ISIR models. Limits (position, effort, velocity) are the LWR 4+
  datasheet values as listed in CentroEPiaggio/kuka-lwr (kuka_lwr.urdf.xacro).

  Frames: link i's frame is DH frame i-1 turned by q_i about its z axis, so every joint
  axis is "0 0 1", every joint origin is a pure offset d along the parent's z plus a
  roll alpha that is an exact multiple of pi/2 (1.5707963267948966). At q = 0 the arm
  points straight up along +z; lwr_link_ee (the flange, frame = DH frame 7) is at
  (0, 0, 0.3105 + 0.4 + 0.39 + 0.078) = (0, 0, 1.1785), axes parallel to the base.

  DYNAMICS - APPROXIMATIONS, NOT AN IDENTIFICATION. KUKA does not publish the LWR's
  per-link parameters, and the published identifications (Gaz, Flacco, De Luca,
  ICRA 2014; Jubien, Gautier, Janot, 2014) give base/regrouped coefficients, not a full
  per-link set. The values below are plausible stand-ins:
    * masses 2.7, 2.7, 2.7, 2.7, 1.7, 1.6, 0.3 kg (+ 2.0 kg base) = 16.4 kg, close to the
      datasheet's 16 kg; the split follows the usual LWR models (RTB mdl_lwr,
      CentroEPiaggio/kuka-lwr: four ~2.3-4 kg arm modules, lighter wrist and flange);
    * centres of mass: the CAD-derived positions of kuka-isir/rtt_lwr (lwr.urdf.xacro)
      rounded to mm and re-expressed in these DH link frames;
    * inertia tensors about the CoM: solid cylinders (mass above, radius 0.06 / 0.055 /
      0.04 m, length of the segment), principal axes along the link frame axes.
  They give physically consistent (positive-definite, triangle-inequality) inertias,
  a realistic gravity load (about 49 N m on joint 2 with the arm horizontal) and a
  realistic mass matrix, which is all the simulation needs. Do not use them to
  compensate a real robot.

  Geometry: simple cylinders for visuals only (the MuJoCo model runtime/models/lwr.xml,
  generated from this file, carries its own capsule collision shapes).
-->
<!-- the built-in LWR 4+ with a continuous last joint (no position limits), for tests/implausible_specs -->
<robot name="kuka_lwr4plus">

  <material name="lwr_orange">
    <color rgba="1.0 0.49 0.0 1.0"/>
  </material>
  <material name="lwr_grey">
    <color rgba="0.5 0.5 0.5 1.0"/>
  </material>

  <!-- Base (link 0): fixed to the world; its inertia never enters the arm dynamics. -->
  <link name="lwr_base_link">
    <inertial>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <mass value="2.0"/>
      <!-- APPROXIMATION: solid cylinder r = 0.07 m, h = 0.11 m -->
      <inertia ixx="0.004466666666666667" ixy="0" ixz="0" iyy="0.004466666666666667" iyz="0"
               izz="0.0049"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.11"/></geometry>
      <material name="lwr_grey"/>
    </visual>
  </link>

  <!-- Joint 1 (A1): DH frame 0 = base frame. -->
  <joint name="lwr_joint_1" type="revolute">
    <parent link="lwr_base_link"/>
    <child link="lwr_link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="176"
           velocity="1.9198621771937625"/>
  </joint>

  <link name="lwr_link_1">
    <inertial>
      <!-- APPROXIMATION (see header): CoM after rtt_lwr CAD, cylinder along z -->
      <origin xyz="0 0.023 0.22" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.01143" iyz="0" izz="0.00486"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.21" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
  </link>

  <!-- Joint 2 (A2): d1 = 0.3105 along z of frame 0, alpha1 = +pi/2. -->
  <joint name="lwr_joint_2" type="revolute">
    <parent link="lwr_link_1"/>
    <child link="lwr_link_2"/>
    <origin xyz="0 0 0.3105" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="176"
           velocity="1.9198621771937625"/>
  </joint>

  <link name="lwr_link_2">
    <inertial>
      <!-- APPROXIMATION: CoM after rtt_lwr CAD; the upper arm runs along local +y -->
      <origin xyz="0 0.074 0.033" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.00486" iyz="0" izz="0.01143"/>
    </inertial>
    <visual>
      <origin xyz="0 0.1 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
  </link>

  <!-- Joint 3 (E1): d2 = 0, alpha2 = -pi/2. -->
  <joint name="lwr_joint_3" type="revolute">
    <parent link="lwr_link_2"/>
    <child link="lwr_link_3"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100"
           velocity="2.234021442552742"/>
  </joint>

  <link name="lwr_link_3">
    <inertial>
      <!-- APPROXIMATION: CoM after rtt_lwr CAD, cylinder along z -->
      <origin xyz="0 -0.023 0.31" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.01143" iyz="0" izz="0.00486"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
  </link>

  <!-- Joint 4 (A3): d3 = 0.4, alpha3 = -pi/2. -->
  <joint name="lwr_joint_4" type="revolute">
    <parent link="lwr_link_3"/>
    <child link="lwr_link_4"/>
    <origin xyz="0 0 0.4" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100"
           velocity="2.234021442552742"/>
  </joint>

  <link name="lwr_link_4">
    <inertial>
      <!-- APPROXIMATION: CoM after rtt_lwr CAD; the forearm runs along local -y -->
      <origin xyz="0 -0.074 0.033" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.00486" iyz="0" izz="0.01143"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.1 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
  </link>

  <!-- Joint 5 (A4): d4 = 0, alpha4 = +pi/2. -->
  <joint name="lwr_joint_5" type="revolute">
    <parent link="lwr_link_4"/>
    <child link="lwr_link_5"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100"
           velocity="3.5604716740684323"/>
  </joint>

  <link name="lwr_link_5">
    <inertial>
      <!-- APPROXIMATION: CoM after rtt_lwr CAD, cylinder r = 0.055 along z -->
      <origin xyz="0 0.021 0.278" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.006952291666666668" ixy="0" ixz="0" iyy="0.006952291666666668" iyz="0"
               izz="0.00257125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.295" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
      <material name="lwr_orange"/>
    </visual>
  </link>

  <!-- Joint 6 (A5): d5 = 0.39, alpha5 = +pi/2. -->
  <joint name="lwr_joint_6" type="revolute">
    <parent link="lwr_link_5"/>
    <child link="lwr_link_6"/>
    <origin xyz="0 0 0.39" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="38"
           velocity="3.2114058236695664"/>
  </joint>

  <link name="lwr_link_6">
    <inertial>
      <!-- APPROXIMATION: CoM after rtt_lwr CAD, wrist as a cylinder r = 0.06, h = 0.12
           along the joint-6 axis (local z) -->
      <origin xyz="0 -0.003 0.0045" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.00336" ixy="0" ixz="0" iyy="0.00336" iyz="0" izz="0.00288"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="lwr_grey"/>
    </visual>
  </link>

  <!-- Joint 7 (A6): d6 = 0, alpha6 = -pi/2. -->
  <joint name="lwr_joint_7" type="continuous">
    <parent link="lwr_link_6"/>
    <child link="lwr_link_7"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="38"
           velocity="3.2114058236695664"/>
  </joint>

  <link name="lwr_link_7">
    <inertial>
      <!-- APPROXIMATION: flange disc r = 0.04 m, h = 0.03 m, CoM 16 mm below the flange -->
      <origin xyz="0 0 0.062" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001425" ixy="0" ixz="0" iyy="0.0001425" iyz="0" izz="0.00024"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.049" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.058"/></geometry>
      <material name="lwr_grey"/>
    </visual>
  </link>

  <!-- Flange: d7 = 0.078 along z of DH frame 6, alpha7 = 0 (DH frame 7). Massless. -->
  <joint name="lwr_joint_ee" type="fixed">
    <parent link="lwr_link_7"/>
    <child link="lwr_link_ee"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
  </joint>

  <link name="lwr_link_ee"/>

</robot>
