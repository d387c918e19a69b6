"""Quickstart: the paper's cell with a 1 kg payload, energy-optimal at T = 3 s and with a free cycle time.

Run: .venv/bin/python examples/quickstart.py [OUT.csv]   (writes the joint trajectory sampled at 1 kHz)
"""

import sys

import numpy as np

from drake_cell import Case, Cell, optimize

cell = Cell.from_yaml("paper_literal").with_changes(payload_kg=1.0)  # a packaged preset, changed in code
case = Case(robot_only=False, drives="regenerative")  # the redundant cell: robot + moving table

fixed = optimize(cell, case, cycle_time=3.0)
free = optimize(cell, case, cycle_time_range=(2.0, 7.0))
for name, solution in (("T = 3 s", fixed), ("free T", free)):
    print(f"{name}: {solution.status.value}, T = {solution.timing.cycle_time_s:.3f} s, binding: {solution.binding}")
    if solution.success:
        motors = ", ".join(f"{joint} {e:.3f} J" for joint, e in solution.energy_per_motor_J.items())
        print(f"  {solution.energy_total_J:.3f} J in all: {motors}, table {solution.energy_table_J:.3f} J")

# The joint trajectory at 1 kHz, as a controller would take it: time, then one column per joint.
trajectory = fixed.robot_trajectory  # a pydrake PiecewisePolynomial
t = np.linspace(0.0, trajectory.end_time(), round(trajectory.end_time() * 1000) + 1)  # both ends included
q = trajectory.vector_values(t)  # (joints, samples)
out = sys.argv[1] if len(sys.argv) > 1 else "quickstart_trajectory.csv"
header = "t_s," + ",".join(cell.joint_names)
np.savetxt(out, np.column_stack([t, q.T]), delimiter=",", header=header, comments="")
print(f"wrote {out}: {len(t)} samples of {', '.join(cell.joint_names)}")
