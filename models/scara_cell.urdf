<?xml version="1.0"?>
<!--
  The redundant robotic cell of Boscariol & Richiedei (2019): an RRP SCARA robot
  (joints j1, j2, j3) and a linear unit (prismatic joint j4 along world X) that
  carries the table frame and the workpiece.

  Frames (docs/design.md): world W = robot base, z up. j1 turns about z at the origin,
  j2 about z at 0.45 m along link 1, j3 slides along +z at 0.35 m along link 2, and
  the end-effector E is the origin of link3, so p_WE.z = q3. The table frame T
  coincides with W when q4 = 0.

  Every mechanical number of the model stands here once, with its unit (SI:
  m, kg, kg m^2) and its source. The electrics, limits and task are in the
  preset YAML that names this file. Visual geometry is for the animation only
  and carries no physics.
-->
<robot name="scara_cell" xmlns:drake="http://drake.mit.edu">

  <!-- Robot column: visual only, fixed to the world. -->
  <link name="base">
    <visual>
      <origin xyz="0 0 0.45"/>
      <geometry><cylinder radius="0.08" length="0.9"/></geometry>
      <material name="robot_base"><color rgba="0.25 0.25 0.28 1"/></material>
    </visual>
  </link>
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base"/>
  </joint>

  <!-- Link 1: 14 kg (paper Table 1), length 0.45 m (paper Table 1).
       assumed: uniform slender rod, COM at L/2 = 0.225 m,
       Izz = m L^2 / 12 = 0.23625 kg m^2; Ixx = 1e-4 kg m^2 (a rod has ~0,
       kept positive for a valid inertia; it does not enter the dynamics of
       joints about z). -->
  <link name="link1">
    <inertial>
      <origin xyz="0.225 0 0"/>
      <mass value="14.0"/>
      <inertia ixx="1e-4" iyy="0.23625" izz="0.23625" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.225 0 0.9"/>
      <geometry><box size="0.55 0.12 0.08"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material>
    </visual>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- assumed: the paper gives no joint range; wide enough for any task. -->
    <limit lower="-3.1" upper="3.1" effort="1e3" velocity="1e3"/>
  </joint>

  <!-- Link 2: 18 kg (paper Table 1), length 0.35 m (paper Table 1).
       assumed: uniform slender rod, COM at 0.175 m, Izz = 0.18375 kg m^2. -->
  <link name="link2">
    <inertial>
      <origin xyz="0.175 0 0"/>
      <mass value="18.0"/>
      <inertia ixx="1e-4" iyy="0.18375" izz="0.18375" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.175 0 0.82"/>
      <geometry><box size="0.45 0.10 0.07"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material>
    </visual>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.45 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- assumed: no joint range in the paper. -->
    <limit lower="-2.9" upper="2.9" effort="1e3" velocity="1e3"/>
  </joint>

  <!-- Link 3 (quill): 2 kg (paper Table 1). assumed: COM on the j3 axis,
       Izz = 1e-4 kg m^2 (docs/design.md); Ixx = Iyy = 1e-4 kg m^2. Its origin is
       the end-effector E; the visual shaft rises from E. -->
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.4"/>
      <geometry><cylinder radius="0.018" length="0.8"/></geometry>
      <material name="robot_quill"><color rgba="0.85 0.85 0.9 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.015"/>
      <geometry><cylinder radius="0.03" length="0.03"/></geometry>
      <material name="robot_tool"><color rgba="0.8 0.1 0.1 1"/></material>
    </visual>
  </link>
  <joint name="j3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.35 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- assumed: the stroke of the quill; the paper's task uses 0 to 0.3 m. -->
    <limit lower="-0.05" upper="0.4" effort="1e3" velocity="1e3"/>
  </joint>

  <!-- Rail of the linear unit: visual only, fixed to the world. -->
  <link name="rail">
    <visual>
      <origin xyz="0.0 0.3 -0.07"/>
      <geometry><box size="2.2 0.12 0.04"/></geometry>
      <material name="rail_grey"><color rgba="0.55 0.55 0.6 1"/></material>
    </visual>
  </link>
  <joint name="rail_weld" type="fixed">
    <parent link="world"/>
    <child link="rail"/>
  </joint>

  <!-- Table of the linear unit with the workpiece: moving mass 5.18 kg
       (paper Table 2). Its origin is the table frame T. assumed: the mass
       is lumped; the inertia only has to be valid (the table translates). -->
  <link name="table">
    <inertial>
      <origin xyz="0 0.3 -0.03"/>
      <mass value="5.18"/>
      <inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0.3 -0.035"/>
      <geometry><box size="1.1 0.5 0.03"/></geometry>
      <material name="table_blue"><color rgba="0.1 0.35 0.85 1"/></material>
    </visual>
    <visual>
      <origin xyz="0.2 0.3 -0.01"/>
      <geometry><box size="0.95 0.35 0.02"/></geometry>
      <material name="workpiece_green"><color rgba="0.2 0.75 0.3 1"/></material>
    </visual>
  </link>
  <joint name="j4" type="prismatic">
    <parent link="world"/>
    <child link="table"/>
    <origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <!-- assumed: the rail's travel; the paper's stroke is 0.8 m. -->
    <limit lower="-0.1" upper="1.0" effort="1e3" velocity="1e3"/>
  </joint>

  <!-- Drives. gear ratio = motor speed / joint speed = 30 (paper Table 1
       writes 1/30 as joint / motor; for j3, 30 rad of motor per metre);
       rotor inertia 1e-4 kg m^2 (paper Table 1). The plant adds the
       reflected inertia n^2 J_m to its mass matrix. The linear unit is a
       direct drive (paper Section 2.2): ratio 1, no rotor. -->
  <transmission name="j1_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="j1_motor">
      <drake:gear_ratio value="30"/>
      <drake:rotor_inertia value="1e-4"/>
    </actuator>
  </transmission>
  <transmission name="j2_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="j2_motor">
      <drake:gear_ratio value="30"/>
      <drake:rotor_inertia value="1e-4"/>
    </actuator>
  </transmission>
  <transmission name="j3_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="j3_motor">
      <drake:gear_ratio value="30"/>
      <drake:rotor_inertia value="1e-4"/>
    </actuator>
  </transmission>
  <transmission name="j4_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="j4_motor">
      <drake:gear_ratio value="1"/>
      <drake:rotor_inertia value="0"/>
    </actuator>
  </transmission>
</robot>
