"""Time-optimal timing of a fixed path under |v| <= v_max and |a| <= a_max, from rest (or from a
given start speed: a robot replanned in motion) to rest.

Along a path parameterised by arclength s with curvature k(s), the acceleration is
a = s'' t + k s'^2 n (tangential and normal parts), so |a| <= a_max bounds the speed by the
curvature, s' <= sqrt(a_max / k), and leaves the tangential part the rest of the "friction
circle", |s''| <= sqrt(a_max^2 - (k s'^2)^2). The fastest profile inside those limits is found by
the classic forward-backward pass over the sampled path (Bobrow, Dubowsky & Gibson 1985; Shin &
McKay 1985, the phase-plane method TOPP-RA generalises): accelerate as hard as allowed forwards
from rest, brake as hard as allowed backwards into rest, keep the lower of the two speeds.

Why not PyPI `toppra`: its constraints are linear per coordinate (a box |v_x|, |v_y|, |v_z| <=
v_max), which lets a diagonal move run sqrt(3) times faster than our Euclidean limits; the norm
limits here are a second-order cone that it does not take. The pass below is O(N) and takes
~0.1 ms for the ~400 samples of a 4 m trajectory (numba).

Curvature is the Menger curvature of three consecutive samples (the circle through them), so a
polyline's corner slows the robot as a tight bend would, and a straight path is run at
L / v_max + v_max / a_max (or 2 sqrt(L / a_max) when too short to reach v_max).
"""

import numba
import numpy as np

MIN_STEP_S = 1e-6  # the least time between two points of a trajectory


def time_optimal_times_s(
    points_world_m: np.ndarray,
    *,
    v_max_mps: float,
    a_max_mps2: float,
    start_speed_mps: float = 0.0,
    speed_limits_mps: np.ndarray | None = None,
) -> np.ndarray:
    """(N,) seconds at which the path's points (N, 3) are reached, from start_speed_mps at the
    first (no faster than braking into the path's end allows) to rest at the last; with
    speed_limits_mps (N,), no faster than those at the points either (the first excepted: the
    robot is at its speed there)."""
    if not (v_max_mps > 0 and a_max_mps2 > 0):
        raise ValueError(f"v_max and a_max must be positive, got {v_max_mps} and {a_max_mps2}")
    points = np.ascontiguousarray(points_world_m, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
        raise ValueError(f"a path to time needs (N >= 2, 3) points, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("the path to time has non-finite points")
    start_speed = float(min(max(start_speed_mps, 0.0), v_max_mps))
    limits = np.full(len(points), float(v_max_mps)) if speed_limits_mps is None else np.asarray(speed_limits_mps, float)
    if limits.shape != (len(points),) or np.any(limits <= 0):
        raise ValueError(f"speed limits must be {len(points)} positive speeds, got shape {limits.shape}")
    times = _times(points, float(v_max_mps), float(a_max_mps2), start_speed, np.minimum(limits, v_max_mps))
    # a repeated point (a zero-length segment: an escape path's first step at the start) takes
    # MIN_STEP_S: the times increase strictly, as a robot following them requires (the simulated
    # robot dropped a trajectory with two equal times, and its goal stayed handed over)
    return times[0] + np.concatenate([[0.0], np.cumsum(np.maximum(np.diff(times), MIN_STEP_S))])


def speeds_mps(points_world_m: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """(N,) speeds at the points of a timed path (central differences; at rest at the ends)."""
    ds = np.linalg.norm(np.diff(points_world_m, axis=0), axis=1)
    dt = np.diff(times_s)
    segment = np.where(dt > 0, ds / np.maximum(dt, 1e-12), 0.0)
    return np.concatenate([[0.0], (segment[:-1] + segment[1:]) / 2, [0.0]])


@numba.njit(cache=True)
def _times(points, v_max, a_max, start_speed, limits_in):
    n = points.shape[0]
    ds = np.zeros(n - 1)
    for i in range(n - 1):
        ds[i] = np.sqrt(((points[i + 1] - points[i]) ** 2).sum())
    curvature = np.zeros(n)
    for i in range(1, n - 1):
        a = points[i] - points[i - 1]
        b = points[i + 1] - points[i]
        c = points[i + 1] - points[i - 1]
        la, lb, lc = ds[i - 1], ds[i], np.sqrt((c**2).sum())
        if la > 1e-12 and lb > 1e-12 and lc > 1e-12:
            cross = np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
            curvature[i] = 2.0 * np.sqrt((cross**2).sum()) / (la * lb * lc)
        elif lc <= 1e-12 and la > 1e-12:  # the path turns back on itself: stop there
            curvature[i] = np.inf
    limit = np.empty(n)
    for i in range(n):
        limit[i] = v_max if curvature[i] <= a_max / v_max**2 else np.sqrt(a_max / curvature[i])
        limit[i] = min(limit[i], limits_in[i])
    limit[0] = start_speed
    limit[n - 1] = 0.0
    forward = np.empty(n)
    forward[0] = start_speed
    for i in range(n - 1):
        forward[i + 1] = min(limit[i + 1], _reachable(forward[i], max(curvature[i], curvature[i + 1]), ds[i], a_max))
    speed = np.empty(n)
    speed[n - 1] = 0.0
    for i in range(n - 2, -1, -1):
        back = _reachable(speed[i + 1], max(curvature[i], curvature[i + 1]), ds[i], a_max)
        speed[i] = min(forward[i], back)
    times = np.zeros(n)
    for i in range(n - 1):
        mean = speed[i] + speed[i + 1]
        if mean > 1e-12:
            times[i + 1] = times[i] + 2.0 * ds[i] / mean
        else:  # a lone segment from rest to rest: accelerate half of it, brake the other half
            times[i + 1] = times[i] + 2.0 * np.sqrt(ds[i] / a_max)
    return times


@numba.njit(cache=True)
def _reachable(speed, curvature, ds, a_max):
    """The speed reachable over ds from `speed` with the tangential acceleration the normal
    acceleration k v^2 leaves inside a_max."""
    normal = curvature * speed * speed
    tangential = np.sqrt(max(a_max * a_max - normal * normal, 0.0))
    return np.sqrt(speed * speed + 2.0 * tangential * ds)
