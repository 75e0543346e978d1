"""The paper's trajectory cost (III-B) with its analytic gradient:

    J = w_coll L_coll + w_dist L_dist + w_acc L_acc + w_jerk L_jerk
    L_coll = sum [max(0, 1 - d(p)/m) + alpha exp(-beta d(p))]     over spline samples p
    L_dist = sum |p_{i+1} - p_i|^2 / L0                           (L0: the seed's length)
    L_acc, L_jerk = mean squared magnitudes of the spline's 2nd and 3rd derivatives

d(p) is the distance to the nearest surface, from the mapper's distance field (trilinear between
cell centres, less the cell's half diagonal: a surface may lie anywhere in an obstacle cell).
"""

from dataclasses import dataclass

import numba
import numpy as np

from liftnav.distance_field import SurfaceDistanceField, trilinear
from liftnav.polyline import arclength_m


@dataclass(frozen=True)
class CostParams:
    margin_m: float = 0.15  # m = 1.5 r
    min_end_margin_m: float = 0.1  # r: near the ends the margin eases no lower than this (end_margins)
    alpha: float = 0.01
    beta: float = 2.0
    w_coll: float = 2000.0
    w_dist: float = 1.0
    w_acc: float = 0.5
    w_jerk: float = 0.5

    def as_array(self) -> np.ndarray:
        """The parameters in the order the compiled cost takes them."""
        return np.array([self.margin_m, self.alpha, self.beta, self.w_coll, self.w_dist, self.w_acc, self.w_jerk])


def end_margins(
    samples_world_m: np.ndarray, *, margin_m: float, start_margin_m: float, goal_margin_m: float, ramp_m: float
) -> np.ndarray:
    """(N,) the collision hinge's margin per spline sample: margin_m, except within ramp_m (by
    arclength) of the ends, where it falls linearly to start_margin_m / goal_margin_m at the ends.

    A robot standing inside the margin (its start) pins the spline's first control point there:
    with the full margin, every sample near it is pushed out and, since the margin cannot be
    reached at the pinned end, the whole degree-8 spline swung sideways (the demo's "go to the tv":
    1.3 m). Near the ends the spline need only keep what the robot itself has there (planning.py
    passes the start's and goal's clearance, at least r, at most the margin)."""
    s = arclength_m(samples_world_m)
    margins = np.full(len(s), float(margin_m))
    if ramp_m <= 0:
        return margins
    for end_margin_m, distance_m in ((start_margin_m, s), (goal_margin_m, s[-1] - s)):
        ramp = np.clip(distance_m / ramp_m, 0.0, 1.0)
        margins = np.minimum(margins, end_margin_m + (margin_m - end_margin_m) * ramp)
    return margins


def cost_and_gradient(
    control_points: np.ndarray,
    bases: tuple[np.ndarray, ...],
    field: SurfaceDistanceField,
    params: CostParams,
    seed_length_m: float,
    margins_m: np.ndarray | None = None,
) -> tuple[float, np.ndarray]:
    """J and dJ/dQ for control points Q (n, 3); margins_m (samples,): the hinge's margin per sample
    (params.margin_m everywhere by default; end_margins)."""
    b0, _, b2, b3 = bases
    if margins_m is None:
        margins_m = np.full(b0.shape[0], params.margin_m)
    return _cost_and_gradient(
        np.ascontiguousarray(control_points, np.float64),
        b0,
        b2,
        b3,
        basis_band(b0, b2, b3),
        field.distance_m,
        field.origin_world_m,
        field.cell_size_m,
        params.as_array(),
        seed_length_m,
        np.ascontiguousarray(margins_m, np.float64),
    )


def basis_band(*bases: np.ndarray) -> np.ndarray:
    """(samples, 2) [first, last + 1) control point index with a non-zero weight in any of the
    basis matrices: a degree-p B-spline sample depends on p + 1 control points only."""
    nonzero = np.zeros(bases[0].shape, bool)
    for b in bases:
        nonzero |= b != 0
    first = np.argmax(nonzero, axis=1)
    last = nonzero.shape[1] - np.argmax(nonzero[:, ::-1], axis=1)
    return np.stack([first, last], axis=1).astype(np.int64)


@numba.njit(cache=True)
def _cost_and_gradient(q, b0, b2, b3, band, field, origin, cell_size_m, weights, seed_length_m, margins_m):
    """The cost and its gradient, the basis products taken over each sample's band only (the
    hinge's margin per sample from margins_m; weights[0], the profile's margin, is not used)."""
    _, alpha, beta, w_coll, w_dist, w_acc, w_jerk = weights
    n = b0.shape[0]
    points = np.zeros((n, 3))
    acceleration = np.zeros((n, 3))
    jerk = np.zeros((n, 3))
    for k in range(n):
        for j in range(band[k, 0], band[k, 1]):
            for a in range(3):
                points[k, a] += b0[k, j] * q[j, a]
                acceleration[k, a] += b2[k, j] * q[j, a]
                jerk[k, a] += b3[k, j] * q[j, a]
    distance, distance_gradient = trilinear(field, points, origin, cell_size_m)
    d_points = np.zeros_like(points)
    cost = 0.0
    for k in range(n):
        margin_m = margins_m[k]
        decay = alpha * np.exp(-beta * distance[k])
        slope = -beta * decay
        cost += w_coll * decay
        if distance[k] < margin_m:
            cost += w_coll * (1.0 - distance[k] / margin_m)
            slope -= 1.0 / margin_m
        for a in range(3):
            d_points[k, a] = w_coll * slope * distance_gradient[k, a]
    for k in range(n - 1):
        for a in range(3):
            step = points[k + 1, a] - points[k, a]
            cost += w_dist * step * step / seed_length_m
            d_step = 2.0 * w_dist * step / seed_length_m
            d_points[k + 1, a] += d_step
            d_points[k, a] -= d_step
    gradient = np.zeros_like(q)
    for k in range(n):
        for a in range(3):
            cost += (w_acc * acceleration[k, a] ** 2 + w_jerk * jerk[k, a] ** 2) / n
            d_acc = 2.0 * w_acc / n * acceleration[k, a]
            d_jerk = 2.0 * w_jerk / n * jerk[k, a]
            for j in range(band[k, 0], band[k, 1]):
                gradient[j, a] += b0[k, j] * d_points[k, a] + b2[k, j] * d_acc + b3[k, j] * d_jerk
    return cost, gradient
