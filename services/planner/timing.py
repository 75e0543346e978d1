"""Time parameterisations that respect v_max and a_max (DESIGN.md "Planning", dynamics).

- A spline trajectory (start link, optimised spline, goal link): the robot accelerates from rest
  along the straight start link at a constant rate, runs the spline at a uniform parameter rate
  u(t) = (t - t0) / T, and brakes to rest along the goal link. T is the least duration with
  |dp/dt| <= v_max and |d2p/dt2| <= a_max on the spline and link accelerations <= a_max, so
  velocity, acceleration and jerk on the spline are the spline's own derivatives scaled by
  1/T, 1/T^2, 1/T^3: smooth (C^7), and the same rule for every profile.
- A polyline (the A* seed without optimisation): a trapezoidal speed profile along its
  arclength that starts and ends at rest.
"""

from dataclasses import dataclass

import numpy as np

from liftnav.polyline import arclength_m


@dataclass
class TimedSpline:
    points_world_m: np.ndarray  # (N, 3): start, start link, the spline samples, goal link, goal
    times_s: np.ndarray  # (N,)
    seconds_per_u: float  # T: the spline at this rate would run u from 0 to 1 in T seconds


def _check_limits(v_max_mps: float, a_max_mps2: float) -> None:
    if not (v_max_mps > 0 and a_max_mps2 > 0):
        raise ValueError(f"v_max and a_max must be positive, got {v_max_mps} and {a_max_mps2}")


def _link(a: np.ndarray, b: np.ndarray, spacing_m: float) -> np.ndarray:
    n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_m)))
    return a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)


def time_spline(
    start_world_m: np.ndarray,
    u: np.ndarray,
    derivatives: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    goal_world_m: np.ndarray,
    *,
    v_max_mps: float,
    a_max_mps2: float,
    link_spacing_m: float = 0.05,
) -> TimedSpline:
    """The spline's samples kept (between the cut-back ends) at parameters u (M,), with derivatives
    (p, dp/du, d2p/du2, d3p/du3), each (M, 3); the links join them to the exact start and goal."""
    _check_limits(v_max_mps, a_max_mps2)
    p, d1, d2, _ = derivatives
    if len(p) < 2:
        raise ValueError("a timed spline needs at least 2 samples")
    speed_u, accel_u = np.linalg.norm(d1, axis=1), np.linalg.norm(d2, axis=1)
    link_start_m = float(np.linalg.norm(p[0] - start_world_m))
    link_goal_m = float(np.linalg.norm(goal_world_m - p[-1]))
    candidates = [speed_u.max() / v_max_mps, np.sqrt(accel_u.max() / a_max_mps2)]
    for link_m, speed in ((link_start_m, speed_u[0]), (link_goal_m, speed_u[-1])):
        # From rest over link_m at a <= a_max: the speed reached is at most sqrt(2 a_max link_m).
        candidates.append(speed / np.sqrt(2 * a_max_mps2 * max(link_m, 1e-9)))
    seconds_per_u = float(max(candidates))
    entry_mps, exit_mps = speed_u[0] / seconds_per_u, speed_u[-1] / seconds_per_u

    def link_times(points: np.ndarray, speed_at_far_end: float, length_m: float) -> np.ndarray:
        s = np.linalg.norm(points - points[0], axis=1)
        if length_m < 1e-9 or speed_at_far_end < 1e-9:
            return np.zeros(len(points))
        acceleration = speed_at_far_end**2 / (2 * length_m)
        return np.sqrt(2 * s / acceleration)

    start_link = _link(start_world_m, p[0], link_spacing_m)
    start_times = link_times(start_link, entry_mps, link_start_m)
    t0 = start_times[-1]
    spline_times = t0 + (u - u[0]) * seconds_per_u
    goal_link = _link(goal_world_m, p[-1], link_spacing_m)[::-1]  # from the spline's end to the goal
    to_go = link_times(goal_link[::-1], exit_mps, link_goal_m)[::-1]  # time left until rest at the goal
    goal_times = spline_times[-1] + (to_go[0] - to_go)
    points = np.vstack([start_link[:-1], p, goal_link[1:]])
    times = np.concatenate([start_times[:-1], spline_times, goal_times[1:]])
    return TimedSpline(points, times, seconds_per_u)


def trapezoidal_times_s(points: np.ndarray, *, v_max_mps: float, a_max_mps2: float) -> np.ndarray:
    """(N,) seconds at which the path's points are reached."""
    _check_limits(v_max_mps, a_max_mps2)
    s = arclength_m(points)
    speed = np.minimum(v_max_mps, np.sqrt(2 * a_max_mps2 * np.minimum(s, s[-1] - s)))
    ds = np.diff(s)
    mean_speed = (speed[:-1] + speed[1:]) / 2
    # Where both ends are at rest (a segment from a standstill), constant acceleration gives
    # dt = sqrt(2 ds / a); otherwise dt = ds / mean speed (exact for constant acceleration).
    dt = np.where(mean_speed > 1e-9, ds / np.maximum(mean_speed, 1e-9), np.sqrt(2 * ds / a_max_mps2))
    return np.concatenate([[0.0], np.cumsum(dt)])
