# A 6-axis articulated arm (the ABB IRB 120's kinematics) beside the paper's linear unit: drake-cell's shipped
# cell "irb120_rail" (irb120_rail.urdf holds the mechanics and the sources of its numbers). The task is a pick
# and place with the tool pointing down. The drives' numbers are assumed (a small servo drive's), the linear
# unit's are the paper's (Table 2); each value's source is on its line.
name: irb120_rail
urdf: irb120_rail.urdf
gravity_m_per_s2: 9.81          # assumed: standard gravity along -z
payload_kg: 0.5                 # assumed: a small part and its gripper's fingers, at the flange
robot:
  tool_frame: tool0             # the flange frame, z out of the flange (irb120_rail.urdf)
  ik_seed: [0.0, 0.3, 0.3, 0.0, 1.0, 0.0]  # assumed: an elbow-up, wrist-down posture to start the IK from
link_mass_distribution:         # as in the URDF
  com_shift_fraction: 0.0
  inertia_scale: 1.0

motors:                         # assumed: a small servo drive per axis (a 200 W class motor, k_t = k_b)
  - {joint: joint_1, viscous_friction_Nms_per_rad: 0.0005, coulomb_friction_Nm: 0.005, resistance_ohm: 2.0, back_emf_Vs_per_rad: 0.3, torque_constant_Nm_per_A: 0.3, peak_torque_Nm: 1.9, peak_power_W: 200.0}   # assumed
  - {joint: joint_2, viscous_friction_Nms_per_rad: 0.0005, coulomb_friction_Nm: 0.005, resistance_ohm: 2.0, back_emf_Vs_per_rad: 0.3, torque_constant_Nm_per_A: 0.3, peak_torque_Nm: 1.9, peak_power_W: 200.0}   # assumed
  - {joint: joint_3, viscous_friction_Nms_per_rad: 0.0005, coulomb_friction_Nm: 0.005, resistance_ohm: 2.0, back_emf_Vs_per_rad: 0.3, torque_constant_Nm_per_A: 0.3, peak_torque_Nm: 1.9, peak_power_W: 200.0}   # assumed
  - {joint: joint_4, viscous_friction_Nms_per_rad: 0.0002, coulomb_friction_Nm: 0.002, resistance_ohm: 4.0, back_emf_Vs_per_rad: 0.15, torque_constant_Nm_per_A: 0.15, peak_torque_Nm: 0.6, peak_power_W: 100.0}   # assumed
  - {joint: joint_5, viscous_friction_Nms_per_rad: 0.0002, coulomb_friction_Nm: 0.002, resistance_ohm: 4.0, back_emf_Vs_per_rad: 0.15, torque_constant_Nm_per_A: 0.15, peak_torque_Nm: 0.6, peak_power_W: 100.0}   # assumed
  - {joint: joint_6, viscous_friction_Nms_per_rad: 0.0002, coulomb_friction_Nm: 0.002, resistance_ohm: 4.0, back_emf_Vs_per_rad: 0.15, torque_constant_Nm_per_A: 0.15, peak_torque_Nm: 0.6, peak_power_W: 100.0}   # assumed

# assumed: wide enough that torque and power bind first (rad/s, rad/s^2, rad/s^3)
joint_limits:
  - {joint: joint_1, max_speed: 4.0, max_acceleration: 40.0, max_jerk: 2000.0}   # assumed (IRB 120: 250 deg/s)
  - {joint: joint_2, max_speed: 4.0, max_acceleration: 40.0, max_jerk: 2000.0}   # assumed
  - {joint: joint_3, max_speed: 4.0, max_acceleration: 40.0, max_jerk: 2000.0}   # assumed
  - {joint: joint_4, max_speed: 6.0, max_acceleration: 60.0, max_jerk: 3000.0}   # assumed (IRB 120: 320 deg/s)
  - {joint: joint_5, max_speed: 6.0, max_acceleration: 60.0, max_jerk: 3000.0}   # assumed
  - {joint: joint_6, max_speed: 8.0, max_acceleration: 80.0, max_jerk: 4000.0}   # assumed (IRB 120: 420 deg/s)

linear_unit:
  joint: rail
  workpiece_frame: workpiece              # on the table (irb120_rail.urdf)
  workpiece_offset_m: [0.0, 0.0, 0.0]      # the URDF's own placement
  viscous_friction_Ns_per_m: 0.001        # paper Table 2
  coulomb_friction_N: 0.02                # paper Table 2
  resistance_ohm: 3.0                     # assumed: as paper_literal (docs/design.md)
  back_emf_Vs_per_m: 3.1                  # paper Table 2
  force_constant_N_per_A: 3.12            # paper Table 2
  stroke_m: 0.4                           # assumed: the X distance from pick to place below

task:
  via_points_m:                           # assumed: pick at x = 0.3, place at x = -0.1 (workpiece frame), 0.2 m lift
    - [0.3, -0.05, 0.0]
    - [0.3, -0.05, 0.1]
    - [0.3, -0.05, 0.2]
    - [-0.1, 0.0, 0.2]
    - [-0.1, 0.0, 0.1]
    - [-0.1, 0.0, 0.0]
  via_point_frames: [workpiece, workpiece, workpiece, workpiece, workpiece, workpiece]
  via_points_at_table_start: 3            # the pick half with the table at its start (as the paper)
  tool_rpy: [3.141592653589793, 0.0, 0.0] # the tool pointing down, its x along world +x, at every via-point

numerics:                                 # as paper_literal
  quadrature_nodes_per_piece: 8
  solver_nodes_per_segment: 16
  min_segment_time_s: 0.05
  rest_speed: 1.0e-9
