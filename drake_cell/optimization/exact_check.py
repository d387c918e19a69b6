"""The exact check of a timing program's point: every constraint with the exact model, and the kink test.

The solver sees the peaks on its grid of nodes; the answer is accepted only where the exact model
(pipeline.evaluation.exact_peaks: the peaks refined between the nodes, the joint ranges, the via-points)
finds it feasible. The exact energy has kinks (where a joint's Coulomb sign flips, where a drive's power
touches zero), on which a solver stalls: such a point is accepted only if no small feasible step along the
timing directions lowers its energy (lowering_step, a first-order check of a kink).
"""

from __future__ import annotations

import numpy as np

from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, PEAK_QUANTITIES, CaseModel, Peaks
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.tangencies import KeptTangencies
from drake_cell.pipeline import freeform
from drake_cell.pipeline.energy import cell_energy
from drake_cell.pipeline.evaluation import exact_peaks
from drake_cell.pipeline.motion import fit_motion
from drake_cell.pipeline.ranges import position_excess, via_position_excess

LOWERING_STEP_S = 1e-4  # the kink test's step along each timing direction (s)
LOWERING_GAIN = 1e-8  # a step lowers E if by more than this (relative)


class ExactCheck:
    """The exact check of points of one program: a fixed cycle time T (s) or a range of them, and the
    tangencies the solve keeps (a step of the kink test keeps each at least as far on its side)."""

    def __init__(
        self,
        model: CaseModel,
        cycle_time: float | None,
        cycle_time_range: tuple[float, float] | None,
        kept: KeptTangencies,
    ):
        self.model = model
        self.cycle_time, self.cycle_time_range = cycle_time, cycle_time_range
        self.kept = kept
        self.nseg = model.num_segments
        self.t_min = model.min_segment_time_s
        self.free_form = model.control_points is not None
        self.bounds = model.limits.stacked()
        self._peaks: tuple[bytes, Peaks] | None = None

    def peaks(self, x: np.ndarray) -> Peaks:
        """The exact peaks of x (raises DrakeCellError if a via-point is out of reach); the last one is kept."""
        key = x.tobytes()
        if self._peaks is None or self._peaks[0] != key:
            self._peaks = (key, exact_peaks(self.model, fit_motion(self.model, x)))
        return self._peaks[1]

    def energy(self, x: np.ndarray) -> float:
        """The exact energy of x (J; IK clamped, as in the solver)."""
        return cell_energy(self.model, fit_motion(self.model, x, clamp=True)).total

    def violation(self, x: np.ndarray) -> tuple[float, str]:
        """The largest relative violation of every constraint at x, with the exact model, and which limit it is
        (where all are met, the limit nearest to its bound)."""
        model, nseg = self.model, self.nseg
        names = model.cell.joint_names
        T = x[:nseg]
        viol = {"segment time >= minimum": float(np.max((self.t_min - T) / self.t_min))}
        Tsum = T.sum()
        if self.cycle_time is not None:
            viol["sum of segment times = T"] = abs(Tsum - self.cycle_time) / self.cycle_time
        else:
            assert self.cycle_time_range is not None
            lo, hi = self.cycle_time_range
            viol["cycle time in range"] = max(lo - Tsum, Tsum - hi) / lo
        if model.plan.table_moves:
            viol["t_a <= T/2"] = (x[nseg] - Tsum / 2) / Tsum
            viol["t_a > 0"] = -x[nseg] / Tsum
            if model.plan.targets_move:
                r, _ = model.plan.reach_excess(x[: model.num_vars])
                k = int(np.argmax(r))
                viol[f"via-point {k + 1} within reach"] = float(r[k]) / model.plan.kinematics.reach_scale_m
                v, _ = via_position_excess(model, x[: model.num_vars])
                _, k, j = np.unravel_index(int(np.argmax(v)), v.shape)
                viol[f"via-point {k + 1}: {names[j]} within its URDF limits"] = float(v.max())
        if self.free_form:
            miss = freeform.via_point_misses(model, x)
            k = int(np.argmax(miss))
            viol[f"via-point {k + 1} passed ({miss[k]:.2g} m off)"] = float(miss[k]) / freeform.VIA_POINT_SCALE_M
        if model.case.position_limits:
            p, _ = position_excess(model, fit_motion(model, x, clamp=True))
            side, j, i = np.unravel_index(int(np.argmax(p)), p.shape)
            where = f"{('lowest', 'highest')[side]} position of {names[j]} in segment {i + 1}"
            viol[f"{where} within the URDF's limits"] = float(p[side, j, i])
        try:
            peaks = self.peaks(x)
        except DrakeCellError as e:
            return np.inf, str(e)
        for q, quantity in enumerate(PEAK_QUANTITIES):
            ratio = getattr(peaks, quantity.field) / self.bounds[q] - 1.0
            j = int(np.argmax(ratio))
            value = getattr(peaks, quantity.field)[j]
            label = f"peak {quantity.words} of {names[j]}: {value:.4g} {quantity.unit} against {self.bounds[q, j]:g}"
            viol[label] = float(ratio[j])
        worst = max(viol, key=viol.__getitem__)
        if viol[worst] <= FEASIBILITY_TOLERANCE:  # all met: name the limit nearest to its bound
            worst = max((k for k in viol if k.startswith("peak")), key=viol.__getitem__)
        return float(max(viol[worst], 0.0)), worst

    def lowering_step(
        self, x: np.ndarray, e0: float, step: float = LOWERING_STEP_S, tol: float = LOWERING_GAIN
    ) -> tuple[np.ndarray, float] | None:
        """A feasible step of +-``step`` s along each timing direction (keeping sum T_i for a fixed T) that
        lowers the exact energy ``e0`` (J) of x by more than ``tol`` relative, and the energy there; or None: a
        first-order check of a kink. A step feasible here keeps every kept tangency at least as far on its side
        as x does (E has an infinite slope beyond; nearer to it, the step would only spend the tangency's
        margin). The free form's control points follow the step to keep the via-points; its step doubles while
        E falls (it stalls farther from its optimum in timing)."""
        kept = None if self.kept.kept is None else self.kept.excess(fit_motion(self.model, x, clamp=True))[0]
        n = self.model.num_vars
        nseg = self.nseg
        dirs = []
        for k in range(n):
            d = np.zeros(n)
            d[k] = 1.0
            if k < nseg and self.cycle_time is not None:
                d[:nseg] -= 1.0 / nseg  # keep the cycle time
            dirs += [d, -d]

        def moved(h: float, d: np.ndarray) -> tuple[np.ndarray, float]:
            y = x + h * np.pad(d, (0, len(x) - n)) / np.linalg.norm(d)
            if self.free_form:
                y = freeform.project(self.model, y)
            return y, self.energy(y)

        for d in dirs:
            y, e = moved(step, d)
            if e < e0 * (1 - tol) and self.violation(y)[0] <= 0:
                if kept is None or np.all(self.kept.excess(fit_motion(self.model, y, clamp=True))[0] <= kept):
                    h = step
                    while self.free_form:
                        z, ez = moved(2 * h, d)
                        if not (ez < e and self.violation(z)[0] <= 0):
                            break
                        y, e, h = z, ez, 2 * h
                    return y - x, e
        return None
