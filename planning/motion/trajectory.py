"""Jerk-limited joint trajectories with ruckig, played back as Drake polynomials.

Every motion is a chain of *state-to-state* segments computed offline with
``Ruckig(dofs).calculate(input, trajectory)``: segment ``i`` starts from the
state (position, velocity, acceleration) at which segment ``i - 1`` ended and
stops at its target. Ruckig's intermediate-waypoint feature (which calls a
network service) is never used: waypoints are separate segments. Every
``Result`` is checked; a failure raises :class:`TrajectoryError`.

A straight Cartesian approach/retreat is a joint path ``q(s)`` (IK samples of
the line, interpolated by a cubic spline in the path parameter ``s``) timed by
a one-dimensional ruckig profile ``s(t)`` whose limits are scaled so that every
joint respects its own velocity, acceleration and jerk limits (verified on the
samples, rescaled if needed).

Segments are sampled at ``sample_dt`` into :class:`JointTrajectory` (times,
positions, velocities, accelerations), which converts to a Drake
``PiecewisePolynomial`` (cubic Hermite, C1) for playback.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory
from scipy.interpolate import CubicSpline


class TrajectoryError(RuntimeError):
    """Ruckig could not compute a segment (invalid input, limits, synchronization)."""


@dataclass(frozen=True)
class JointLimits:
    """Per-joint kinematic limits, arrays of shape (n,).

    Attributes
    ----------
    max_velocity, max_acceleration, max_jerk : (n,) float
        rad/s, rad/s^2, rad/s^3 (m/... for prismatic joints), all > 0.
    lower, upper : (n,) float
        Position limits (rad or m); may be +-inf.
    """

    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_jerk: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self):
        arrays = {}
        for name in ("max_velocity", "max_acceleration", "max_jerk", "lower", "upper"):
            a = np.array(getattr(self, name), dtype=float).reshape(-1)
            a.setflags(write=False)
            arrays[name] = a
            object.__setattr__(self, name, a)
        n = arrays["max_velocity"].size
        if any(a.size != n for a in arrays.values()):
            raise ValueError("all joint limit arrays must have the same length")
        for name in ("max_velocity", "max_acceleration", "max_jerk"):
            if not np.all(arrays[name] > 0) or not np.all(np.isfinite(arrays[name])):
                raise ValueError(f"{name} must be finite and > 0")
        if np.any(arrays["lower"] > arrays["upper"]):
            raise ValueError("lower position limit above upper")

    @property
    def num_dofs(self) -> int:
        return int(self.max_velocity.size)


@dataclass(frozen=True)
class JointTrajectory:
    """A sampled joint trajectory.

    Attributes
    ----------
    times : (k,) float
        s, strictly increasing, ``times[0]`` = start time.
    q, v, a : (k, n) float
        Positions, velocities and accelerations at ``times``.
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float).reshape(-1)
        k = t.size
        if k < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("a trajectory needs >= 2 strictly increasing times")
        for name in ("q", "v", "a"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 2 or arr.shape[0] != k:
                raise ValueError(f"{name} must be ({k}, n), got {arr.shape}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "times", t)

    @property
    def start_time(self) -> float:
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    @property
    def duration(self) -> float:
        return self.end_time - self.start_time

    def shifted(self, t0: float) -> "JointTrajectory":
        """The same trajectory starting at time ``t0``."""
        return JointTrajectory(self.times - self.times[0] + t0, self.q, self.v, self.a)

    def to_piecewise_polynomial(self):
        """A Drake ``PiecewisePolynomial`` (cubic Hermite through q with v)."""
        from pydrake.trajectories import PiecewisePolynomial  # Drake only for this export: ruckig needs none

        return PiecewisePolynomial.CubicHermite(self.times, self.q.T, self.v.T)


def concatenate(parts: Sequence[JointTrajectory]) -> JointTrajectory:
    """Join trajectories end to start (each shifted to begin where the last ended).

    The joint state must match at every junction (as chained segments do);
    the duplicated junction sample is dropped.
    """
    if not parts:
        raise ValueError("nothing to concatenate")
    t0 = parts[0].start_time
    times, qs, vs, as_ = [], [], [], []
    for i, part in enumerate(parts):
        p = part.shifted(t0)
        if i > 0:
            if not np.allclose(p.q[0], qs[-1][-1], atol=1e-6):
                raise ValueError(f"segment {i} does not start where segment {i - 1} ended")
            sl = slice(1, None)
        else:
            sl = slice(None)
        times.append(p.times[sl])
        qs.append(p.q[sl])
        vs.append(p.v[sl])
        as_.append(p.a[sl])
        t0 = p.end_time
    return JointTrajectory(np.concatenate(times), np.vstack(qs), np.vstack(vs), np.vstack(as_))


def stationary(q: np.ndarray, duration: float, start_time: float = 0.0) -> JointTrajectory:
    """Hold ``q`` (n,) for ``duration`` s."""
    if duration <= 0:
        raise ValueError("duration must be > 0")
    q = np.asarray(q, dtype=float).reshape(1, -1)
    z = np.zeros_like(q)
    return JointTrajectory(np.array([start_time, start_time + duration]),
                           np.vstack([q, q]), np.vstack([z, z]), np.vstack([z, z]))


def _check(result: Result, what: str) -> None:
    if result not in (Result.Working, Result.Finished):
        raise TrajectoryError(f"ruckig failed on {what}: {result.name}")


def _sample(traj: Trajectory, n: int, sample_dt: float):
    duration = float(traj.duration)
    k = max(2, int(math.ceil(duration / sample_dt)) + 1)
    times = np.linspace(0.0, duration, k)
    q = np.empty((k, n))
    v = np.empty((k, n))
    a = np.empty((k, n))
    for i, t in enumerate(times):
        qi, vi, ai = traj.at_time(float(t))
        q[i], v[i], a[i] = qi, vi, ai
    return times, q, v, a


def ruckig_segment(q0: np.ndarray, q1: np.ndarray, limits: JointLimits, sample_dt: float,
                   v0: np.ndarray | None = None, a0: np.ndarray | None = None) -> JointTrajectory:
    """Time-optimal jerk-limited motion from state ``(q0, v0, a0)`` to rest at ``q1``.

    Parameters
    ----------
    q0, q1 : (n,) float
        Start and target joint positions.
    limits : JointLimits
    sample_dt : float
        s, sampling interval of the returned trajectory.
    v0, a0 : (n,) float, optional
        Start velocity and acceleration (default zero).

    Raises
    ------
    TrajectoryError
        ruckig reported an error (the result's name is in the message).
    """
    n = limits.num_dofs
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    q1 = np.asarray(q1, dtype=float).reshape(-1)
    if q0.size != n or q1.size != n:
        raise ValueError(f"q0, q1 must have {n} entries")
    if sample_dt <= 0:
        raise ValueError("sample_dt must be > 0")
    v0 = np.zeros(n) if v0 is None else np.asarray(v0, dtype=float).reshape(n)
    a0 = np.zeros(n) if a0 is None else np.asarray(a0, dtype=float).reshape(n)
    for name, q in (("start", q0), ("target", q1)):
        if np.any(q < limits.lower - 1e-9) or np.any(q > limits.upper + 1e-9):
            raise TrajectoryError(f"ruckig segment {name} outside the joint position limits")
    otg = Ruckig(n)
    inp = InputParameter(n)
    inp.current_position = q0.tolist()
    inp.current_velocity = v0.tolist()
    inp.current_acceleration = a0.tolist()
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = limits.max_velocity.tolist()
    inp.max_acceleration = limits.max_acceleration.tolist()
    inp.max_jerk = limits.max_jerk.tolist()
    traj = Trajectory(n)
    _check(otg.calculate(inp, traj), "a joint segment")
    if traj.duration <= 0.0:  # already at the target: a short hold keeps times increasing
        return stationary(q1, sample_dt)
    times, q, v, a = _sample(traj, n, sample_dt)
    return JointTrajectory(times, q, v, a)


def chain(waypoints: Sequence[np.ndarray], limits: JointLimits, sample_dt: float) -> JointTrajectory:
    """Chained state-to-state segments through ``waypoints`` (m, n), stopping at each."""
    pts = [np.asarray(w, dtype=float).reshape(-1) for w in waypoints]
    if len(pts) < 2:
        raise ValueError("need at least two waypoints")
    parts = []
    state = (pts[0], np.zeros(limits.num_dofs), np.zeros(limits.num_dofs))
    for target in pts[1:]:
        seg = ruckig_segment(state[0], target, limits, sample_dt, v0=state[1], a0=state[2])
        parts.append(seg)
        state = (seg.q[-1], seg.v[-1], seg.a[-1])
    return concatenate(parts)


def path_segment(q_path: np.ndarray, limits: JointLimits, sample_dt: float,
                 max_rescale: int = 8) -> JointTrajectory:
    """Time a geometric joint path ``q(s)`` (e.g. a straight Cartesian line) with ruckig.

    Parameters
    ----------
    q_path : (m, n) float
        Joint configurations at equally spaced path parameters ``s = 0..m-1``
        (IK samples of the line); interpolated by a cubic spline.
    limits : JointLimits
    sample_dt : float

    Returns
    -------
    JointTrajectory
        Starts and ends at rest; velocities, accelerations and jerks of every
        joint are within ``limits`` (checked on the samples).
    """
    Q = np.asarray(q_path, dtype=float)
    if Q.ndim != 2 or Q.shape[0] < 2 or Q.shape[1] != limits.num_dofs:
        raise ValueError(f"q_path must be (m >= 2, {limits.num_dofs})")
    m = Q.shape[0]
    s_knots = np.arange(m, dtype=float)
    spline = CubicSpline(s_knots, Q, axis=0, bc_type="natural" if m > 2 else "not-a-knot")
    s_dense = np.linspace(0.0, m - 1.0, 20 * m)
    d1 = np.abs(spline(s_dense, 1)).max(axis=0)
    d2 = np.abs(spline(s_dense, 2)).max(axis=0)
    d3 = np.abs(spline(s_dense, 3)).max(axis=0)
    eps = 1e-12
    # s-limits from the joints' limits: |q'| sdot <= v etc. (leading terms), then verified.
    vs = float(np.min(limits.max_velocity / np.maximum(d1, eps)))
    as_ = float(np.min(limits.max_acceleration / np.maximum(d1 + d2, eps)))
    js = float(np.min(limits.max_jerk / np.maximum(d1 + 3 * d2 + d3, eps)))
    scale = 1.0
    for _ in range(max_rescale):
        one = JointLimits([vs * scale], [as_ * scale], [js * scale], [0.0], [m - 1.0])
        seg = ruckig_segment([0.0], [m - 1.0], one, sample_dt)
        s, sd, sdd = seg.q[:, 0], seg.v[:, 0], seg.a[:, 0]
        s = np.clip(s, 0.0, m - 1.0)
        q = spline(s)
        v = spline(s, 1) * sd[:, None]
        a = spline(s, 2) * sd[:, None] ** 2 + spline(s, 1) * sdd[:, None]
        q[0], q[-1] = Q[0], Q[-1]
        v[0] = v[-1] = 0.0
        out = JointTrajectory(seg.times, q, v, a)
        if within_limits(out, limits, tolerance=0.0):
            return out
        scale *= 0.7
    raise TrajectoryError("path segment could not be timed within the joint limits")


def within_limits(traj: JointTrajectory, limits: JointLimits, tolerance: float = 1e-6) -> bool:
    """Whether sampled velocity, acceleration and (finite-difference) jerk respect ``limits``.

    ``tolerance`` is relative (0.01 = 1 % over the limit allowed).
    """
    f = 1.0 + tolerance
    if np.any(np.abs(traj.v) > limits.max_velocity * f + 1e-9):
        return False
    if np.any(np.abs(traj.a) > limits.max_acceleration * f + 1e-9):
        return False
    jerk = np.diff(traj.a, axis=0) / np.diff(traj.times)[:, None]
    if np.any(np.abs(jerk) > limits.max_jerk * f + 1e-6):
        return False
    return True
