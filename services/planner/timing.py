"""The trajectory's timing under v_max and a_max (docs/architecture.md "Planning", dynamics).

- The trajectory the robot flies (start link, optimised spline, goal link, or the A* seed's
  polyline) is timed time-optimally along its path, from rest to rest (time_optimal.py): as fast
  as the speed, the curvature and the acceleration limits allow at every point.
- For comparing profiles (the benchmark's jerk columns) the spline also gets a uniform parameter
  rate u(t) = (t - t0) / T: T is the least duration with |dp/dt| <= v_max and |d2p/dt2| <= a_max
  on the spline and the links reachable from rest, so velocity, acceleration and jerk are the
  spline's own derivatives scaled by 1/T, 1/T^2, 1/T^3 and the same rule holds for every profile;
  run at a common (longer) duration they compare shapes at equal time.
"""

from dataclasses import dataclass

import numpy as np

from liftnav.polyline import resample
from services.planner.time_optimal import time_optimal_times_s


@dataclass
class TimedSpline:
    points_world_m: np.ndarray  # (N, 3): [the way out,] start, start link, the spline samples, goal link, goal
    times_s: np.ndarray  # (N,) time-optimal
    seconds_per_u: float  # T of the uniform-rate timing (for jerk comparisons)


def uniform_rate_seconds_per_u(
    derivatives: tuple[np.ndarray, ...], link_start_m: float, link_goal_m: float, *, v_max_mps: float, a_max_mps2: float
) -> float:
    """T: the least duration of u in [0, 1] at a uniform rate within v_max and a_max, the spline's
    end speeds reachable from rest over the links."""
    _, d1, d2, *_ = derivatives
    speed_u, accel_u = np.linalg.norm(d1, axis=1), np.linalg.norm(d2, axis=1)
    candidates = [speed_u.max() / v_max_mps, np.sqrt(accel_u.max() / a_max_mps2)]
    for link_m, speed in ((link_start_m, speed_u[0]), (link_goal_m, speed_u[-1])):
        # From rest over link_m at a <= a_max: the speed reached is at most sqrt(2 a_max link_m).
        candidates.append(speed / np.sqrt(2 * a_max_mps2 * max(link_m, 1e-9)))
    return float(max(candidates))


def time_spline(
    start_world_m: np.ndarray,
    derivatives: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    goal_world_m: np.ndarray,
    *,
    v_max_mps: float,
    a_max_mps2: float,
    link_spacing_m: float = 0.02,
    prefix_world_m: np.ndarray | None = None,
) -> TimedSpline:
    """The spline's samples kept between the cut-back ends, with derivatives (p, dp/du, d2p/du2,
    d3p/du3), each (M, 3) at evenly spaced u, joined by straight links to the exact start and goal;
    prefix_world_m (K, 3): the points flown before the start (the way out of the inflation layer),
    timed with the rest, from rest at its first point."""
    p = derivatives[0]
    if len(p) < 2:
        raise ValueError("a timed spline needs at least 2 samples")
    start_link = resample(np.vstack([start_world_m, p[0]]), link_spacing_m)
    goal_link = resample(np.vstack([p[-1], goal_world_m]), link_spacing_m)
    prefix = np.zeros((0, 3)) if prefix_world_m is None else np.asarray(prefix_world_m, float)
    points = np.vstack([prefix, start_link[:-1], p, goal_link[1:]])
    seconds_per_u = uniform_rate_seconds_per_u(
        derivatives,
        float(np.linalg.norm(p[0] - start_world_m)),
        float(np.linalg.norm(goal_world_m - p[-1])),
        v_max_mps=v_max_mps,
        a_max_mps2=a_max_mps2,
    )
    times = time_optimal_times_s(points, v_max_mps=v_max_mps, a_max_mps2=a_max_mps2)
    return TimedSpline(points, times, seconds_per_u)
