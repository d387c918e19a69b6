"""Analytic kinematics of the RRP SCARA, with the link lengths read from the plant.

Joint 1 turns about z at the world origin, joint 2 about z at L1 along link 1,
joint 3 slides along +z at L2 along link 2; p_WE = (L1 c1 + L2 c12, L1 s1 + L2 s12, q3).
"""

from __future__ import annotations

import numpy as np

from drake_cell.errors import DrakeCellError


def forward_kinematics(q: np.ndarray, link_lengths: np.ndarray) -> np.ndarray:
    """p_WE (..., 3) of joint positions q (..., 3)."""
    L1, L2 = link_lengths
    q1, q2, q3 = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([L1 * np.cos(q1) + L2 * np.cos(q1 + q2), L1 * np.sin(q1) + L2 * np.sin(q1 + q2), q3], -1)


def reach_excess(p_WE: np.ndarray, link_lengths: np.ndarray) -> np.ndarray:
    """How far (m) each point lies outside the annulus |L1 - L2| <= r <= L1 + L2 (<= 0 inside)."""
    L1, L2 = link_lengths
    r = np.hypot(p_WE[..., 0], p_WE[..., 1])
    return np.maximum(r - (L1 + L2), abs(L1 - L2) - r)


def inverse_kinematics(
    p_WE: np.ndarray,
    link_lengths: np.ndarray,
    elbow_sign: float,
    label: str = "point",
    strict: bool = True,
) -> np.ndarray:
    """Joint positions (n, 3) reaching the points p_WE (n, 3) on the elbow branch sign(q2) = elbow_sign.

    Raises DrakeCellError naming the first point out of reach and by how many millimetres;
    with ``strict=False`` (inside the solver, which constrains the reach) it clamps instead.
    """
    p_WE = np.atleast_2d(np.asarray(p_WE, dtype=float))
    L1, L2 = link_lengths
    excess = reach_excess(p_WE, link_lengths)
    if strict and np.any(excess > 0):
        k = int(np.argmax(excess > 0))
        raise DrakeCellError(
            f"{label} {k + 1} at {np.round(p_WE[k], 4).tolist()} m is out of the robot's reach "
            f"by {1e3 * excess[k]:.1f} mm"
        )
    x, y, z = p_WE.T
    c2 = np.clip((x**2 + y**2 - L1**2 - L2**2) / (2 * L1 * L2), -1.0, 1.0)
    q2 = elbow_sign * np.arccos(c2)
    q1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.stack([q1, q2, z], -1)


def ik_jacobian_inverse(q: np.ndarray, link_lengths: np.ndarray) -> np.ndarray:
    """dq/dp_WE (n, 3, 3) at joint positions q (n, 3): the inverse of the FK Jacobian.

    At the edge of the reach (q2 = 0 or pi) the Jacobian is singular: there, where the solver's
    clamped IK puts a point it has not yet brought back into reach, this is the pseudo-inverse.
    """
    L1, L2 = link_lengths
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    J = np.zeros((len(q), 3, 3))
    J[:, 0, 0] = -L1 * np.sin(q1) - L2 * np.sin(q12)
    J[:, 0, 1] = -L2 * np.sin(q12)
    J[:, 1, 0] = L1 * np.cos(q1) + L2 * np.cos(q12)
    J[:, 1, 1] = L2 * np.cos(q12)
    J[:, 2, 2] = 1.0
    return np.linalg.pinv(J)
