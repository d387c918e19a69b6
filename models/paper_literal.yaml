# The paper's cell, read literally (Boscariol & Richiedei 2019; docs/design.md,
# "The paper preset"). The mechanics (link masses, lengths, inertias, gear
# ratios, rotor inertias, the table's moving mass) are in the URDF named below.
# Units are in the field names; each value's source is on its line.
name: paper_literal
urdf: scara_cell.urdf
gravity_m_per_s2: 9.81          # assumed: standard gravity along -z (docs/design.md frames)
payload_kg: 0.0                 # assumed: the paper names no payload (docs/design.md)
robot:
  tool_frame: link3             # assumed: the quill's origin is the end-effector E (docs/design.md frames)
  ik_seed: []                   # the SCARA's IK is analytic
link_mass_distribution:         # relative to the URDF's uniform slender rods (docs/design.md)
  com_shift_fraction: 0.0       # assumed: COM at mid-link, as in the URDF
  inertia_scale: 1.0            # assumed: I_zz = m L^2 / 12 about the COM, as in the URDF

motors:                         # motor-side values, paper Table 1
  - joint: j1
    viscous_friction_Nms_per_rad: 0.001   # paper Table 1
    coulomb_friction_Nm: 0.002            # paper Table 1
    resistance_ohm: 3.0                   # paper Table 1
    back_emf_Vs_per_rad: 0.6              # paper Table 1
    torque_constant_Nm_per_A: 0.6         # paper Table 1
    peak_torque_Nm: 2.5                   # paper Table 1 (printed "N": a torque)
    peak_power_W: 75.0                    # paper Table 1
  - joint: j2
    viscous_friction_Nms_per_rad: 0.001   # paper Table 1
    coulomb_friction_Nm: 0.002            # paper Table 1
    resistance_ohm: 3.0                   # paper Table 1
    back_emf_Vs_per_rad: 0.6              # paper Table 1
    torque_constant_Nm_per_A: 0.6         # paper Table 1
    peak_torque_Nm: 2.5                   # paper Table 1
    peak_power_W: 75.0                    # paper Table 1
  - joint: j3
    viscous_friction_Nms_per_rad: 0.001   # paper Table 1
    coulomb_friction_Nm: 0.002            # paper Table 1
    resistance_ohm: 3.5                   # paper Table 1
    back_emf_Vs_per_rad: 0.6              # paper Table 1
    torque_constant_Nm_per_A: 0.6         # paper Table 1
    peak_torque_Nm: 1.5                   # paper Table 1
    peak_power_W: 50.0                    # paper Table 1

# Joint-side kinematic bounds (rad/s, rad/s^2, rad/s^3 for j1, j2; m/s, m/s^2,
# m/s^3 for j3). assumed: the paper gives none and says its optima stay
# "comfortably within" them; chosen wide so that torque and power bind first.
joint_limits:
  - {joint: j1, max_speed: 5.0, max_acceleration: 50.0, max_jerk: 2000.0}   # assumed
  - {joint: j2, max_speed: 5.0, max_acceleration: 50.0, max_jerk: 2000.0}   # assumed
  - {joint: j3, max_speed: 2.0, max_acceleration: 30.0, max_jerk: 2000.0}   # assumed

linear_unit:
  joint: j4
  workpiece_frame: table                  # assumed: the table frame T = the world frame at q4 = 0 (docs/design.md)
  workpiece_offset_m: [0.0, 0.0, 0.0]      # the URDF's own placement
  viscous_friction_Ns_per_m: 0.001        # paper Table 2
  coulomb_friction_N: 0.02                # paper Table 2
  resistance_ohm: 3.0                     # assumed: not given; as the SCARA's j1, j2 motors (docs/design.md)
  back_emf_Vs_per_m: 3.1                  # paper Table 2
  force_constant_N_per_A: 3.12            # paper Table 2
  stroke_m: 0.8                           # assumed: the X distance from pick to place, paper Table 3 (docs/design.md)

task:
  via_points_m:                           # in the table frame T, paper Table 3
    - [0.6, 0.2, 0.0]
    - [0.6, 0.2, 0.2]
    - [0.6, 0.2, 0.3]
    - [-0.2, 0.4, 0.3]
    - [-0.2, 0.4, 0.2]
    - [-0.2, 0.4, 0.0]
  via_point_frames: [workpiece, workpiece, workpiece, workpiece, workpiece, workpiece]  # paper Table 3: table frame
  via_points_at_table_start: 3            # paper Fig. 5: the pick half with the table at its start (docs/design.md)
  elbow_sign: 1.0                         # assumed: the IK branch with q2 > 0 (docs/design.md)
  tool_rpy: []                            # a SCARA's tool keeps its orientation

numerics:
  quadrature_nodes_per_piece: 8           # Gauss-Legendre nodes per smooth piece (the reported energy)
  solver_nodes_per_segment: 16            # grid of the peaks in the solver: Gauss-Legendre nodes and the ends
  min_segment_time_s: 0.05                # lower bound on each T_i in the optimiser
  rest_speed: 1.0e-9                      # |qd| (rad/s, m/s) at or below this is rest: no Coulomb term (rounding)
