"""The free-form problem on a case model: the B-spline's decision vector, its via-point equalities, its starts.

The decision vector is x = (t_1 - t_0, ..., t_{N-1} - t_{N-2}[, t_a], P.ravel()): the timing vector of the
434 (here the intervals between the instants t_k at which the robot passes its via-points, t_0 = 0 and
t_{N-1} = T), then the K x nj control points row by row. The first and last three control points are the
first and last via-points (rest at both ends); every interior via-point k is an equality constraint
q(t_k) = q_target_k(x), the target following the table with the synchronized via timing (drake_cell.cell.via_plan).
"""

from __future__ import annotations

import numpy as np
from pydrake.trajectories import BsplineTrajectory, Trajectory
from scipy.linalg.lapack import dpbtrf, dtbtrs  # pyright: ignore[reportAttributeAccessIssue]  # from the compiled _flapack

from drake_cell.cell.case_model import CaseModel
from drake_cell.errors import DrakeCellError
from drake_cell.numerics.samples import dense
from drake_cell.pipeline.energy import velocity_pieces
from drake_cell.pipeline.motion import fit_motion, samples_at
from drake_cell.timing import Timing
from drake_cell.trajectories.bspline import DEGREE, REST_POINTS, basis_matrix, from_drake

VIA_POINT_SCALE_M = 1e-3  # a via-point's miss counts relative to this: FEASIBILITY_TOLERANCE (1e-6) is 1 nm


def decision_vector(model: CaseModel, timing: Timing, robot_trajectory: Trajectory | None) -> np.ndarray:
    """The decision vector of a timing and, for the free form, of its B-spline (DrakeCellError unless that is
    the model's: K control points on clamped uniform knots over the timing's [0, T], held at the end
    via-points)."""
    x = model.vector(timing)
    if model.control_points is None:
        return x
    assert isinstance(robot_trajectory, BsplineTrajectory)  # a free-form model's trajectory
    P, T = from_drake(robot_trajectory)
    if len(P) != model.control_points or not np.isclose(T, timing.cycle_time_s, rtol=1e-12, atol=0.0):
        raise DrakeCellError(
            f"free-form trajectory: expected {model.control_points} control points over [0, {timing.cycle_time_s:g}] "
            f"s, got {len(P)} over [0, {T:g}] s"
        )
    x = np.concatenate([x, P.ravel()])
    index, value = held_entries(model)
    if not np.allclose(x[index], value, rtol=0.0, atol=1e-12):
        raise DrakeCellError("free-form trajectory: its first and last three control points are not the end via-points")
    return x


def split(model: CaseModel, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The timing vector and the control points (K, nj) of a decision vector."""
    assert model.control_points is not None  # a free-form model
    nv = model.num_vars
    return x[:nv], x[nv:].reshape(model.control_points, model.num_joints)


def pass_fractions(model: CaseModel, x: np.ndarray) -> np.ndarray:
    """u_k = t_k / T of every via-point (N,)."""
    T = x[: model.num_segments]
    return np.concatenate([[0.0], np.cumsum(T)]) / np.sum(T)


def end_points(model: CaseModel) -> np.ndarray:
    """The first and last via-points in joint space (2, nj): the spline's held end control points. They do not
    depend on the timing (the table is at its start at t = 0 and at its end at t = T, by either via timing;
    the interior ones, which do, are clamped to the reach here)."""
    q, _ = model.joint_targets(np.full(model.num_vars, 1.0), clamp=True)
    return q[[0, -1]]


def fixed_mask(model: CaseModel) -> np.ndarray:
    """Which control points are held at the ends (K,)."""
    assert model.control_points is not None  # a free-form model
    K = model.control_points
    held = np.zeros(K, dtype=bool)
    held[:REST_POINTS] = held[K - REST_POINTS :] = True
    return held


def held_entries(model: CaseModel) -> tuple[np.ndarray, np.ndarray]:
    """The decision vector's entries of the held control points, and their values (the end via-points)."""
    ends = end_points(model)
    assert model.control_points is not None  # a free-form model
    K, nj = model.control_points, model.num_joints
    P = np.zeros((K, nj))
    P[:REST_POINTS], P[K - REST_POINTS :] = ends[0], ends[1]
    held = np.repeat(fixed_mask(model), nj)
    return model.num_vars + np.flatnonzero(held), P.ravel()[held]


def via_errors(
    model: CaseModel, x: np.ndarray, gradient: bool = False, clamp: bool = False
) -> tuple[np.ndarray, np.ndarray | None]:
    """q(t_k) - q_target_k of the interior via-points (N - 2, nj), and its gradient (nvar, N - 2, nj) if asked."""
    assert model.control_points is not None  # a free-form model
    timing, P = split(model, x)
    K, nseg = model.control_points, model.num_segments
    u = pass_fractions(model, x)[1:-1]
    B = basis_matrix(K, u)
    target, d_target = model.joint_targets(timing, gradient, clamp)
    err = B @ P - target[1:-1]
    if not gradient:
        return err, None
    assert d_target is not None  # asked for
    d = np.zeros((len(x), *err.shape))
    # u_k = t_k / T: du_k / dT_i = ([i < k] - u_k) / T for the durations i = 0 .. N - 2
    k = np.arange(1, nseg)
    du = ((np.arange(nseg)[:, None] < k[None, :]) - u[None, :]) / np.sum(timing[:nseg])
    d[:nseg] = du[:, :, None] * (basis_matrix(K, u, 1) @ P)[None]
    d[: model.num_vars] -= d_target[:, 1:-1]
    nv, nj = model.num_vars, model.num_joints
    for j in range(nj):  # d q_j(t_k) / d P[m, j] = B[k, m]
        d[nv + j :: nj, :, j] = B.T
    return err, d


def via_point_misses(model: CaseModel, x: np.ndarray) -> np.ndarray:
    """How far (m) the tool passes from each via-point (N,): the plant's forward kinematics of q(t_k) against
    the via-point where the via plan puts it at t_k."""
    assert model.control_points is not None  # a free-form model
    timing, P = split(model, x)
    q = basis_matrix(model.control_points, pass_fractions(model, x)) @ P
    p_W, _ = model.plan.world_positions(timing)
    return np.linalg.norm(model.cell.tool_positions(q) - p_W, axis=1)


def control_point_metric(model: CaseModel, x: np.ndarray) -> np.ndarray:
    """The Gauss-Newton Hessian (nvar, nvar) at x of the drives' copper losses, sum_j R_j / k_t,j^2 times the
    integral of tau_m,j^2 (Eq. 5's dominant term) on the energy's quadrature nodes: the solver measures the
    control points in its Cholesky factor's units, in which the energy's curvature is about the identity."""
    motion = fit_motion(model, x, gradient=True, clamp=True)
    _, (seg, s, w) = velocity_pieces(model, motion.spline)
    sm = samples_at(model, motion, seg, s)
    assert sm.motor.d_torque is not None  # fitted with gradients
    d_tau = dense(sm.motor.d_torque, sm.slots)  # (nvar, nj, n)
    d = model.drive
    weight = (2 * d.resistance / d.torque_constant**2) * (w * motion.spline.durations[seg])[None, :]  # (nj, n)
    flat = (d_tau * np.sqrt(weight)[None]).reshape(len(x), -1)
    return flat @ flat.T


def whitening(model: CaseModel, x: np.ndarray, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """U and its inverse (len(free), len(free)): the upper Cholesky factor of control_point_metric at x on the free
    control points ``free`` (ascending), U^T U = the metric. A control point shares knot intervals with the next
    five only: the metric is banded, and LAPACK's banded factor and triangular solve (unthreaded, unlike the dense
    ones, which stall for tenths of a second on a busy machine) give U and U^-1."""
    metric = control_point_metric(model, x)[np.ix_(free, free)]
    n, kd = len(free), DEGREE * model.num_joints + model.num_joints - 1
    band = np.zeros((kd + 1, n))  # LAPACK's upper band storage: band[kd + i - j, j] = metric[i, j]
    for d in range(kd + 1):
        band[kd - d, d:] = np.diagonal(metric, d)
    factor, info = dpbtrf(band)
    inverse, info_inv = dtbtrs(factor, np.eye(n))
    if info or info_inv:
        raise DrakeCellError(
            f"free-form whitening: the control points' metric is singular (LAPACK info {info or info_inv})"
        )
    U = np.zeros((n, n))
    i = np.arange(n)
    for d in range(kd + 1):
        U[i[: n - d], i[d:]] = factor[kd - d, d:]
    return U, inverse


def fit(model: CaseModel, timing: np.ndarray, trajectory: Trajectory, samples_per_interval: int = 8) -> np.ndarray:
    """The decision vector of the B-spline nearest to ``trajectory`` (least squares on a uniform grid), through
    the via-points exactly at the pass times of ``timing`` (a warm start from a 434 optimum, or another K's)."""
    assert model.control_points is not None  # a free-form model
    K = model.control_points
    T = float(np.sum(timing[: model.num_segments]))
    u = np.linspace(0.0, 1.0, samples_per_interval * (K - 5) + 1)
    q = np.asarray(trajectory.vector_values((u * T).tolist())).T  # (m, nj)
    return _constrained_fit(model, timing, basis_matrix(K, u), q)


def project(model: CaseModel, x: np.ndarray) -> np.ndarray:
    """x with the least change of its free control points that passes every via-point exactly (to rounding)."""
    assert model.control_points is not None  # a free-form model
    timing, P = split(model, x)
    return _constrained_fit(model, timing, np.eye(model.control_points), P)


def _constrained_fit(model: CaseModel, timing: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """argmin |A P - b| over the free control points, the held ones at the end via-points, subject to the
    interior via equalities at the pass times of ``timing`` (one KKT solve for all joints)."""
    assert model.control_points is not None  # a free-form model
    K, nj = model.control_points, model.num_joints
    held = fixed_mask(model)
    x = np.concatenate([timing, np.zeros(nj * K)])
    index, value = held_entries(model)
    x[index] = value
    P = x[model.num_vars :].reshape(K, nj)
    C = basis_matrix(K, pass_fractions(model, x)[1:-1])
    target = model.joint_targets(timing, clamp=True)[0][1:-1]
    Af, Cf = A[:, ~held], C[:, ~held]
    rhs_b = b - A[:, held] @ P[held]
    rhs_d = target - C[:, held] @ P[held]
    nf, nc = Af.shape[1], Cf.shape[0]
    kkt = np.block([[Af.T @ Af, Cf.T], [Cf, np.zeros((nc, nc))]])
    sol = np.linalg.solve(kkt, np.concatenate([Af.T @ rhs_b, rhs_d]))
    P[~held] = sol[:nf]
    return np.concatenate([timing, P.ravel()])
