"""The timing of a 434 motion: the spline's segment durations and the table's acceleration time."""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.errors import DrakeCellError

# Every duration of a timing (a segment, t_a, a cycle time) lies in [MIN_DURATION_S, MAX_DURATION_S]: shorter
# or longer is a typo, not a motion (the dynamics scale with 1/T^3 and the samples with T).
MIN_DURATION_S = 1e-3
MAX_DURATION_S = 1e4


def default_accel_time(cycle_time_s: float) -> float:
    """The table's acceleration time t_a (s) when none is given: T / 3, the double-S's symmetric thirds
    (accelerate, cruise, decelerate), which the paper finds energy-optimal under its via timing (Section 3.1)."""
    return cycle_time_s / 3


# The cycle times of the paper's Figs. 2 and 7, 2 s to 7 s: the default range of a cycle-time sweep (from its
# long end down) and of the paper study's free-cycle-time search (s).
PAPER_CYCLE_TIME_RANGE_S = (2.0, 7.0)


@dc.dataclass(frozen=True)
class Timing:
    """Segment durations T_1..T_{N-1} (s) of the robot's spline and the table's acceleration time t_a (s;
    None for the robot alone). The cycle time is their sum T = sum T_i (paper Eq. 22)."""

    segment_times_s: tuple[float, ...]
    accel_time_s: float | None = None

    def __post_init__(self):
        values = [*np.ravel(np.asarray(self.segment_times_s, dtype=object)), self.accel_time_s]
        if any(isinstance(v, (bool, np.bool_)) for v in values):
            raise DrakeCellError(
                f"timing: expected numbers in s, got {self.segment_times_s!r} and t_a {self.accel_time_s!r} (a boolean)"
            )
        try:
            T = tuple(float(t) for t in np.ravel(np.asarray(self.segment_times_s, dtype=float)))
            ta = None if self.accel_time_s is None else float(self.accel_time_s)
        except (TypeError, ValueError):
            raise DrakeCellError(
                f"timing: expected numbers in s, got {self.segment_times_s!r} and t_a {self.accel_time_s!r}"
            ) from None
        object.__setattr__(self, "segment_times_s", T)
        object.__setattr__(self, "accel_time_s", ta)

    @property
    def cycle_time_s(self) -> float:
        return float(np.sum(self.segment_times_s))

    @property
    def via_times_s(self) -> np.ndarray:
        """The instants the robot passes its via-points: 0, T_1, T_1 + T_2, ..., T."""
        return np.concatenate([[0.0], np.cumsum(self.segment_times_s)])

    def check(self, num_via: int, robot_only: bool) -> Timing:
        """This timing, checked for a task of num_via via-points; t_a defaults to T/3 for the redundant cell.

        Raises DrakeCellError on a wrong count or a non-physical value."""
        T = np.asarray(self.segment_times_s)
        if T.size != num_via - 1:
            raise DrakeCellError(
                f"segment times: expected {num_via - 1} values (N - 1 for {num_via} via-points), got {T.size}"
            )
        if not np.all(np.isfinite(T)) or np.any(T <= 0):
            raise DrakeCellError(f"segment times: expected positive values in s, got {T.tolist()}")
        if np.any(T < MIN_DURATION_S) or np.any(T > MAX_DURATION_S):
            raise DrakeCellError(
                f"segment times: expected values from {MIN_DURATION_S:g} to {MAX_DURATION_S:g} s, got {T.tolist()}"
            )
        if robot_only:
            return Timing(self.segment_times_s)
        ta = default_accel_time(self.cycle_time_s) if self.accel_time_s is None else self.accel_time_s
        check_accel_time(self.cycle_time_s, ta)
        return Timing(self.segment_times_s, ta)

    def to_json(self) -> dict:
        return {"segment_times_s": list(self.segment_times_s), "accel_time_s": self.accel_time_s}

    @classmethod
    def from_json(cls, data: dict) -> Timing:
        if not isinstance(data, dict) or not isinstance(data.get("segment_times_s"), list):
            raise DrakeCellError(f"timing: expected an object with a list 'segment_times_s', got {data!r}")
        ta = data.get("accel_time_s")
        if ta is not None and (isinstance(ta, bool) or not isinstance(ta, (int, float))):
            raise DrakeCellError(f"timing: expected 'accel_time_s' as a number or null, got {ta!r}")
        return cls(tuple(data["segment_times_s"]), ta)


def _is_time(value) -> bool:
    return (
        isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool) and np.isfinite(value)
    )


def check_cycle_times(cycle_time: float | None, cycle_time_range: tuple[float, float] | None) -> None:
    """DrakeCellError unless exactly one of a cycle time in (0, MAX_DURATION_S] s and a range (lower, upper) with
    0 < lower < upper <= MAX_DURATION_S s is given (the one check of optimize's and the timing program's)."""
    if (cycle_time is None) == (cycle_time_range is None):
        raise DrakeCellError("optimize: give either cycle_time or cycle_time_range")
    if cycle_time is not None and not (_is_time(cycle_time) and 0 < cycle_time <= MAX_DURATION_S):
        raise DrakeCellError(
            f"cycle time: expected a positive time of at most {MAX_DURATION_S:g} s, got {cycle_time!r}"
        )
    if cycle_time_range is not None:
        if not (isinstance(cycle_time_range, (tuple, list)) and len(cycle_time_range) == 2):
            raise DrakeCellError(f"cycle time range: expected two times (lower, upper) in s, got {cycle_time_range!r}")
        lo, hi = cycle_time_range
        if not (_is_time(lo) and _is_time(hi) and 0 < lo < hi <= MAX_DURATION_S):
            raise DrakeCellError(
                f"cycle time range: expected 0 < lower < upper <= {MAX_DURATION_S:g} s, got {lo!r}, {hi!r}"
            )


def check_accel_time(T: float, ta: float) -> None:
    """Raises DrakeCellError unless t_a is in [MIN_DURATION_S, T/2] (the paper's (0, T/2], less a typo's 0)."""
    if not (MIN_DURATION_S <= ta <= T / 2 * (1 + 1e-12)):
        raise DrakeCellError(
            f"accel time t_a = {ta:g} s: expected a value in (0, T/2] = (0, {T / 2:g}] s, at least {MIN_DURATION_S:g} s"
        )
