"""Time parameterisation of a path: a trapezoidal speed profile along its arclength that starts
and ends at rest and respects v_max and a_max."""

import numpy as np

from liftnav.polyline import arclength_m


def trapezoidal_times_s(points: np.ndarray, *, v_max_mps: float, a_max_mps2: float) -> np.ndarray:
    """(N,) seconds at which the path's points are reached."""
    if v_max_mps <= 0 or a_max_mps2 <= 0:
        raise ValueError("v_max and a_max must be positive")
    s = arclength_m(points)
    speed = np.minimum(v_max_mps, np.sqrt(2 * a_max_mps2 * np.minimum(s, s[-1] - s)))
    ds = np.diff(s)
    mean_speed = (speed[:-1] + speed[1:]) / 2
    # Where both ends are at rest (a segment from a standstill), constant acceleration gives
    # dt = sqrt(2 ds / a); otherwise dt = ds / mean speed (exact for constant acceleration).
    dt = np.where(mean_speed > 1e-9, ds / np.maximum(mean_speed, 1e-9), np.sqrt(2 * ds / a_max_mps2))
    return np.concatenate([[0.0], np.cumsum(dt)])
