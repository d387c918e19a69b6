"""The timing program's limit rows g <= bound, and which of them the program holds.

The rows, in this order: the peak of each bounded quantity (pipeline.peaks.QUANTITIES) of each joint in each
segment over its bound (<= 1); with the synchronized via timing, each via-point's excess over the robot's
reach (m, <= 0) and each via-point's joint targets past the URDF's limits (relative to the joint's range,
<= 0); with ``Case.position_limits``, each joint's lowest and highest position in each segment past the
URDF's limits (<= 0). The program holds the rows that matter near its start (screen): peaks above a
fraction of their bound, every reach and position row; the rest are re-checked on the answer, and are brought
in where one comes near. A row's bound in the program can be polished, that much inside, and is restored as a
solve ends.
"""

from __future__ import annotations

import numpy as np

from drake_cell.cell.case_model import CaseModel
from drake_cell.pipeline.peaks import NQ


class LimitRows:
    """The limit rows of one case model's program: their count, bounds and units, and the screened set."""

    def __init__(self, model: CaseModel):
        nj, npieces = model.num_joints, model.num_spline_segments
        self.n_peaks = NQ * nj * npieces
        reach = model.num_via if model.plan.targets_move else 0
        via = 2 * model.num_via * nj if model.plan.targets_move else 0
        position = 2 * nj * npieces if model.case.position_limits else 0
        self.n_g = self.n_peaks + reach + via + position
        self.upper = np.ones(self.n_g)  # every row's bound: peaks / bound <= 1; reach and position excess <= 0
        self.upper[self.n_peaks :] = 0.0
        # The unit of each row in the relative violations of the exact check (the reach in m, of the arm's length).
        self.unit = np.ones(self.n_g)
        if reach:
            self.unit[self.n_peaks : self.n_peaks + reach] = model.plan.kinematics.reach_scale_m
        self.peak_scale = np.repeat(model.limits.stacked().ravel(), npieces)  # each peak row's bound (quantity, joint)
        self.rows = np.arange(self.n_g)  # the rows in the program
        self.bounds = self.upper  # their bounds in the program (polished: inside ``upper``)

    @property
    def peak_rows(self) -> np.ndarray:
        """The peak rows in the program."""
        return self.rows[self.rows < self.n_peaks]

    def of_program(self, g: np.ndarray) -> np.ndarray:
        """The program's rows of the constraint values g: the limit rows it holds, then every row of g from n_g
        on (the free form's via-points and the kept tangencies)."""
        return np.concatenate([g[self.rows], g[self.n_g :]])

    def screen(self, g: np.ndarray, fraction: float, fresh: bool) -> bool:
        """Holds the rows that matter at a point whose constraint values are g: peaks above ``fraction`` of their
        bound, every other row; unless ``fresh``, keeps the rows already held with their bounds. Whether the
        rows changed."""
        keep = (np.arange(self.n_g) >= self.n_peaks) | (g[: self.n_g] >= fraction)
        if not fresh:
            keep[self.rows] = True
        rows = np.flatnonzero(keep)
        if np.array_equal(rows, self.rows):
            return False
        bounds = self.upper[rows]
        if not fresh:  # the rows already there keep their (polished) bounds
            bounds[np.isin(rows, self.rows)] = self.bounds
        self.rows, self.bounds = rows, bounds
        return True

    def polish(self, violation: float) -> None:
        """Every held row's bound moved inside by twice ``violation`` (relative, in each row's unit)."""
        self.bounds = self.bounds - 2 * violation * self.unit[self.rows]

    def restore(self) -> None:
        """The held rows' own bounds again (the end of a solve)."""
        self.bounds = self.upper[self.rows]
