"""Clamped uniform B-splines of degree p (paper III-B, p = 8): the curve and its derivatives are
linear in the control points, so each is a fixed (samples x control points) basis matrix.

The knots are uniform inside and repeated p + 1 times at the ends, so the curve starts at the
first control point and ends at the last: fixing those two targets the exact start and goal.
The parameter u runs over [0, 1]; derivatives are with respect to u.
"""

from functools import lru_cache

import numpy as np
from scipy.interpolate import BSpline


def clamped_knots(n_control: int, degree: int) -> np.ndarray:
    if n_control <= degree:
        raise ValueError(f"a degree-{degree} B-spline needs more than {degree} control points, got {n_control}")
    interior = np.linspace(0.0, 1.0, n_control - degree + 1)[1:-1]
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


def greville_abscissae(n_control: int, degree: int) -> np.ndarray:
    """(n_control,) the means of each control point's degree interior knots: control points at
    these fractions of a straight segment make the spline run along it at a uniform rate in u
    (linear precision), where evenly spaced ones bunch its parameter near the clamped ends, the
    curve still straight but its derivatives in u large there (its jerk in u a thousand times a
    bend's: the benchmark's max jerk sat at the cut-back ends)."""
    knots = clamped_knots(n_control, degree)
    return np.array([knots[i + 1 : i + degree + 1].mean() for i in range(n_control)])


@lru_cache(maxsize=64)
def basis_matrices(n_control: int, degree: int, n_samples: int, max_derivative: int = 3) -> tuple[np.ndarray, ...]:
    """(B0, B1, ...): Bd @ Q is the d-th derivative at n_samples u evenly in [0, 1], each (n_samples, n_control)."""
    spline = BSpline(clamped_knots(n_control, degree), np.eye(n_control), degree)
    u = np.linspace(0.0, 1.0, n_samples)
    matrices = [spline(u)] + [spline.derivative(d)(u) for d in range(1, max_derivative + 1)]
    for matrix in matrices:
        matrix.setflags(write=False)
    return tuple(matrices)
