"""The solver's variables y of a timing program, and the decision vector x they stand for.

The 434's y is x = (T_1..T_{N-1}, t_a). The free form's y is the timing vector, then the free control points in
units that whiten the energy's curvature at the run's start: x = offset + basis y (the held control points, at
the cycle's ends, are no variables). With SNOPT, each duration is scaled by its start, so that its first
quasi-Newton steps are of the right size for short and long segments alike (about 13 % fewer evaluations).
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import ExtractGradient
from pydrake.solvers import MathematicalProgram

from drake_cell.cell.case_model import CaseModel
from drake_cell.pipeline import freeform


class SolverVariables:
    """The map between a program's solver variables y and the decision vector x, and their scaling."""

    def __init__(self, model: CaseModel):
        self.model = model
        self.free_form = model.control_points is not None
        self.basis: np.ndarray | None = None  # set at each start of a free-form run
        self.offset = np.zeros(model.num_decision_vars)
        self.free = np.zeros(0, dtype=int)  # the free form's free control points' entries of x
        if self.free_form:
            held, self.offset[held] = freeform.held_entries(model)
            self.free = np.setdiff1d(np.arange(model.num_vars, model.num_decision_vars), held)
        self.count = model.num_vars + len(self.free)
        self.scale: np.ndarray | None = None  # in a solve: the program's variable scaling, z's gradient's diagonal
        self._scale_checked = False  # whether z's own gradient was found to be it

    def decision(self, y: np.ndarray) -> np.ndarray:
        """The decision vector x of the solver's variables y."""
        return y if self.basis is None else self.offset + self.basis @ y

    def solver_vector(self, x: np.ndarray) -> np.ndarray:
        """The solver's variables of a decision vector, with the free control points' units whitened at x."""
        if not self.free_form:
            return x
        nv = self.model.num_vars
        U, inverse = freeform.whitening(self.model, x, self.free)
        self.basis = np.zeros((len(x), nv + len(self.free)))
        self.basis[:nv, :nv] = np.eye(nv)
        self.basis[self.free, nv:] = inverse
        return np.concatenate([x[:nv], U @ x[self.free]])

    def scale_durations(self, prog: MathematicalProgram, variables: np.ndarray, x: np.ndarray) -> None:
        """Each duration's variable in units of its value at x (at least the minimum segment time)."""
        nv = self.model.num_vars
        for v, scale in zip(variables[:nv], np.maximum(x[:nv], self.model.min_segment_time_s), strict=True):
            prog.SetVariableScaling(v, float(scale))

    def read_scaling(self, prog: MathematicalProgram, count: int) -> None:
        """The program's variable scaling, for chain() (at the start of each run)."""
        self.scale, self._scale_checked = np.ones(count), False
        for i, scale in prog.GetVariableScaling().items():
            self.scale[i] = scale

    def gradient(self, grad_x: np.ndarray, z) -> np.ndarray:
        """A gradient with respect to x as the solver takes it: through the basis to y, then times the gradient
        that z (y as autodiff) carries, the program's variable scaling. In a solve, that diagonal is checked
        once against z's, then used as it is (extracting z's took a tenth of the free form's evaluation)."""
        grad = grad_x if self.basis is None else grad_x @ self.basis
        if self.scale is None or not self._scale_checked:
            dz = ExtractGradient(z)
            if self.scale is None or not np.array_equal(dz, np.diag(self.scale)):
                return grad @ dz
            self._scale_checked = True
        return grad * self.scale

    def release(self) -> None:
        """The end of a solve: no scaling known."""
        self.scale = None
