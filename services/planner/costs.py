"""The trajectory cost with its analytic gradient, in one of two quadratures (CostParams.form):

`samples`, the paper's (III-B), summed over the spline's N samples p_k:

    J = w_coll sum_k phi(d(p_k)) + w_dist sum_k |p_{k+1} - p_k|^2 / L0
        + w_acc mean_k |p''_k|^2 + w_jerk mean_k |p'''_k|^2,
    phi(d) = max(0, 1 - d/m) + alpha exp(-beta d)

`integral`, each term an integral over the curve (issue 37), flown uniformly in u in a time
T = L0 / v (v: nominal_speed_mps):

    J = w_coll int phi(d) ds + w_dist int |dp/dt|^2 dt / v + w_acc int |d2p/dt2|^2 dt
        + w_jerk int |d3p/dt3|^2 dt

Summed per sample, the paper's repulsion grows with the sample count while its length term
falls with it (sum |step|^2 ~ L^2 / N), and a short path's repulsion outweighed its length (a
0.29 m hop was optimised into a 1.41 m loop). As integrals, every term is in metres (w_coll
per metre of arclength inside the margin, w_dist per metre of length, w_acc and w_jerk in s^3/m
and s^5/m), a curve's cost does not depend on the sample count, and a bend's optimal shape does not
depend on the length of the path it lies on. Evaluated at the samples: ds = |p'| du (so the
repulsion's gradient has a part along the curve's tangent), dt = T du, derivatives in t those
in u over T, T^2, T^3.

d(p) is the distance to the nearest surface, from the mapper's distance field (trilinear between
cell centres, less the cell's half diagonal: a surface may lie anywhere in an obstacle cell).
"""

from dataclasses import dataclass
from typing import Literal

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
    form: Literal["samples", "integral"] = "samples"
    nominal_speed_mps: float = 1.0  # integral: the uniform speed the time integrals are taken at

    def coefficients(self, n_samples: int, seed_length_m: float) -> np.ndarray:
        """[alpha, beta, c_coll, c_dist, c_acc, c_jerk, per arclength (1.0) or per sample (0.0)]:
        the compiled cost's weights of phi(d_k) (times |dp/du| at p_k when per arclength), of
        sum |p_(k+1) - p_k|^2, of sum |d2p/du2|^2 and of sum |d3p/du3|^2 over the samples, the
        per-sample terms each also weighted by quadrature_weights."""
        if self.form == "samples":
            c = (self.w_coll, self.w_dist / seed_length_m, self.w_acc / n_samples, self.w_jerk / n_samples, 0.0)
        elif self.form == "integral":
            du = 1.0 / (n_samples - 1)
            t = seed_length_m / self.nominal_speed_mps
            c = (self.w_coll, self.w_dist / (seed_length_m * du), self.w_acc / t**3, self.w_jerk / t**5, 1.0)
        else:
            raise ValueError(f"unknown cost form {self.form!r}: samples or integral")
        return np.array([self.alpha, self.beta, *c])

    def quadrature_weights(self, n_samples: int) -> np.ndarray:
        """(n_samples,) each sample's weight in the per-sample terms: 1 (the paper's sums), or the
        trapezoid rule's du over u in [0, 1] (the integrals; the ends count half)."""
        if self.form == "samples":
            return np.ones(n_samples)
        weights = np.full(n_samples, 1.0 / (n_samples - 1))
        weights[[0, -1]] /= 2
        return weights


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
    b0, b1, b2, b3 = bases
    if margins_m is None:
        margins_m = np.full(b0.shape[0], params.margin_m)
    return _cost_and_gradient(
        np.ascontiguousarray(control_points, np.float64),
        b0,
        b1,
        b2,
        b3,
        basis_band(b0, b1, b2, b3),
        field.distance_m,
        field.origin_world_m,
        field.cell_size_m,
        params.coefficients(b0.shape[0], seed_length_m),
        params.quadrature_weights(b0.shape[0]),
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
def _cost_and_gradient(q, b0, b1, b2, b3, band, field, origin, cell_size_m, coefficients, quadrature, margins_m):
    """The cost and its gradient (CostParams.coefficients and quadrature_weights), the basis
    products taken over each sample's band only, the hinge's margin per sample from margins_m."""
    alpha, beta, c_coll, c_dist, c_acc, c_jerk, per_arclength = coefficients
    n = b0.shape[0]
    points = np.zeros((n, 3))
    velocity = np.zeros((n, 3))
    acceleration = np.zeros((n, 3))
    jerk = np.zeros((n, 3))
    for k in range(n):
        for j in range(band[k, 0], band[k, 1]):
            for a in range(3):
                points[k, a] += b0[k, j] * q[j, a]
                velocity[k, a] += b1[k, j] * q[j, a]
                acceleration[k, a] += b2[k, j] * q[j, a]
                jerk[k, a] += b3[k, j] * q[j, a]
    distance, distance_gradient = trilinear(field, points, origin, cell_size_m)
    d_points = np.zeros_like(points)
    d_velocity = np.zeros_like(points)
    cost = 0.0
    for k in range(n):
        margin_m = margins_m[k]
        phi = alpha * np.exp(-beta * distance[k])
        slope = -beta * phi
        if distance[k] < margin_m:
            phi += 1.0 - distance[k] / margin_m
            slope -= 1.0 / margin_m
        speed = quadrature[k]
        if per_arclength > 0.0:
            norm = np.sqrt(velocity[k, 0] ** 2 + velocity[k, 1] ** 2 + velocity[k, 2] ** 2)
            if norm > 1e-12:
                for a in range(3):
                    d_velocity[k, a] = c_coll * phi * quadrature[k] * velocity[k, a] / norm
            speed *= norm
        cost += c_coll * phi * speed
        for a in range(3):
            d_points[k, a] = c_coll * slope * speed * distance_gradient[k, a]
    for k in range(n - 1):
        for a in range(3):
            step = points[k + 1, a] - points[k, a]
            cost += c_dist * step * step
            d_step = 2.0 * c_dist * step
            d_points[k + 1, a] += d_step
            d_points[k, a] -= d_step
    gradient = np.zeros_like(q)
    for k in range(n):
        for a in range(3):
            cost += quadrature[k] * (c_acc * acceleration[k, a] ** 2 + c_jerk * jerk[k, a] ** 2)
            d_acc = 2.0 * c_acc * quadrature[k] * acceleration[k, a]
            d_jerk = 2.0 * c_jerk * quadrature[k] * jerk[k, a]
            for j in range(band[k, 0], band[k, 1]):
                gradient[j, a] += b0[k, j] * d_points[k, a] + b1[k, j] * d_velocity[k, a] + b2[k, j] * d_acc
                gradient[j, a] += b3[k, j] * d_jerk
    return cost, gradient
