<?xml version="1.0"?>
<!--
  A 6-axis articulated arm on the paper's linear unit (drake-cell's shipped cell "irb120_rail").

  The arm's kinematics are those of the ABB IRB 120 (a common small industrial arm), from its public
  product specification (ABB 3HAC035960-001, "Product specification IRB 120"): axis 2 at 290 mm above
  the base, upper arm 270 mm, forearm offset 70 mm, forearm 302 mm, wrist to flange 72 mm; the joint
  ranges are the specification's (+-165, +-110, -110..+70, +-160, +-120, +-400 degrees). The link masses,
  inertias, gear ratios and rotor inertias are assumed (the specification gives only the arm's total
  mass, 25 kg, base included): plausible values, labelled "assumed" on each element.

  Frames: world W = the robot's base, z up. At q = 0 the upper arm stands vertical and the forearm
  points along +x; joint axes z, y, y, x, y, x (the IRB 120's). tool0 is the flange frame, its z axis
  out of the flange. The linear unit is the paper's (Table 2): the rail (joint "rail") along world X,
  0.35 m beside the robot, carrying the table; the workpiece frame is on the table.
-->
<robot name="irb120_rail" xmlns:drake="http://drake.mit.edu">
  <link name="base_link">
    <visual><origin xyz="0 0 -0.05"/><geometry><cylinder radius="0.09" length="0.1"/></geometry>
      <material name="robot_base"><color rgba="0.25 0.25 0.28 1"/></material></visual>
  </link>
  <joint name="base_weld" type="fixed"><parent link="world"/><child link="base_link"/></joint>

  <!-- turntable and shoulder housing: assumed 6.0 kg, COM and inertia of a plain solid of its size. -->
  <link name="link_1">
    <inertial><origin xyz="0 0 0.145"/><mass value="6.0"/>
      <inertia ixx="0.045" iyy="0.045" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.145"/><geometry><cylinder radius="0.07" length="0.29"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material></visual>
  </link>
  <!-- upper arm: assumed 5.0 kg, COM and inertia of a plain solid of its size. -->
  <link name="link_2">
    <inertial><origin xyz="0 0 0.135"/><mass value="5.0"/>
      <inertia ixx="0.035" iyy="0.035" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.135"/><geometry><box size="0.08 0.1 0.27"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material></visual>
  </link>
  <!-- elbow housing with the wrist motors: assumed 3.0 kg, COM and inertia of a plain solid of its size. -->
  <link name="link_3">
    <inertial><origin xyz="0.03 0 0.035"/><mass value="3.0"/>
      <inertia ixx="0.006" iyy="0.006" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.03 0 0.035"/><geometry><box size="0.12 0.1 0.1"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material></visual>
  </link>
  <!-- forearm: assumed 2.0 kg, COM and inertia of a plain solid of its size. -->
  <link name="link_4">
    <inertial><origin xyz="0.15 0 0"/><mass value="2.0"/>
      <inertia ixx="0.002" iyy="0.016" izz="0.016" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.15 0 0"/><geometry><box size="0.302 0.07 0.07"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material></visual>
  </link>
  <!-- wrist: assumed 0.8 kg, COM and inertia of a plain solid of its size. -->
  <link name="link_5">
    <inertial><origin xyz="0.036 0 0"/><mass value="0.8"/>
      <inertia ixx="0.0005" iyy="0.0006" izz="0.0006" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.036 0 0"/><geometry><box size="0.072 0.06 0.06"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material></visual>
  </link>
  <!-- flange: assumed 0.2 kg, COM and inertia of a plain solid of its size. -->
  <link name="link_6">
    <inertial><origin xyz="0.01 0 0"/><mass value="0.2"/>
      <inertia ixx="5e-05" iyy="5e-05" izz="5e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.01 0 0"/><geometry><cylinder radius="0.02" length="0.02"/></geometry>
      <material name="robot_orange"><color rgba="0.95 0.45 0.05 1"/></material></visual>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.87979" upper="2.87979" effort="1e3" velocity="1e3"/>  <!-- IRB 120 specification -->
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.29"/><axis xyz="0 1 0"/>
    <limit lower="-1.91986" upper="1.91986" effort="1e3" velocity="1e3"/>  <!-- IRB 120 specification -->
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.27"/><axis xyz="0 1 0"/>
    <limit lower="-1.91986" upper="1.22173" effort="1e3" velocity="1e3"/>  <!-- IRB 120 specification -->
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 0 0.07"/><axis xyz="1 0 0"/>
    <limit lower="-2.79253" upper="2.79253" effort="1e3" velocity="1e3"/>  <!-- IRB 120 specification -->
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0.302 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" effort="1e3" velocity="1e3"/>  <!-- IRB 120 specification -->
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0.072 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-6.98132" upper="6.98132" effort="1e3" velocity="1e3"/>  <!-- IRB 120 specification -->
  </joint>
  <!-- The flange frame: z out of the flange (along link_6's x). -->
  <link name="tool0"/>
  <joint name="tool0_weld" type="fixed"><parent link="link_6"/><child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/></joint>

  <!-- The linear unit (paper Table 2): rail fixed to the world, table 5.18 kg moving along world X. -->
  <link name="rail_bed">
    <visual><origin xyz="0.2 0.35 -0.07"/><geometry><box size="1.6 0.12 0.04"/></geometry>
      <material name="rail_grey"><color rgba="0.55 0.55 0.6 1"/></material></visual>
  </link>
  <joint name="rail_bed_weld" type="fixed"><parent link="world"/><child link="rail_bed"/></joint>
  <link name="carriage">
    <inertial><origin xyz="0 0 -0.03"/><mass value="5.18"/>
      <inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.035"/><geometry><box size="0.7 0.4 0.03"/></geometry>
      <material name="table_blue"><color rgba="0.1 0.35 0.85 1"/></material></visual>
  </link>
  <joint name="rail" type="prismatic">
    <parent link="world"/><child link="carriage"/>
    <origin xyz="0 0.35 0"/><axis xyz="1 0 0"/>  <!-- assumed: 0.35 m beside the robot -->
    <limit lower="-0.1" upper="0.6" effort="1e3" velocity="1e3"/>
  </joint>
  <link name="workpiece"/>
  <joint name="workpiece_weld" type="fixed"><parent link="carriage"/><child link="workpiece"/>
    <origin xyz="0 0 0"/></joint>
  <transmission name="joint_1_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_1_motor"><drake:gear_ratio value="100"/><drake:rotor_inertia value="2e-5"/></actuator>
  </transmission>  <!-- assumed: harmonic-drive-like ratio, a small servo motor's rotor -->
  <transmission name="joint_2_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_2_motor"><drake:gear_ratio value="100"/><drake:rotor_inertia value="2e-5"/></actuator>
  </transmission>  <!-- assumed: harmonic-drive-like ratio, a small servo motor's rotor -->
  <transmission name="joint_3_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_3_motor"><drake:gear_ratio value="100"/><drake:rotor_inertia value="2e-5"/></actuator>
  </transmission>  <!-- assumed: harmonic-drive-like ratio, a small servo motor's rotor -->
  <transmission name="joint_4_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_4_motor"><drake:gear_ratio value="80"/><drake:rotor_inertia value="2e-5"/></actuator>
  </transmission>  <!-- assumed: harmonic-drive-like ratio, a small servo motor's rotor -->
  <transmission name="joint_5_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_5_motor"><drake:gear_ratio value="80"/><drake:rotor_inertia value="2e-5"/></actuator>
  </transmission>  <!-- assumed: harmonic-drive-like ratio, a small servo motor's rotor -->
  <transmission name="joint_6_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="joint_6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="joint_6_motor"><drake:gear_ratio value="50"/><drake:rotor_inertia value="2e-5"/></actuator>
  </transmission>  <!-- assumed: harmonic-drive-like ratio, a small servo motor's rotor -->
  <transmission name="rail_drive">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="rail"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="rail_motor"><drake:gear_ratio value="1"/><drake:rotor_inertia value="0"/></actuator>
  </transmission>  <!-- a direct drive, as the paper's (Section 2.2) -->
</robot>
