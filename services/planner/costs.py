"""The paper's trajectory cost (III-B) with its analytic gradient:

    J = w_coll L_coll + w_dist L_dist + w_acc L_acc + w_jerk L_jerk
    L_coll = sum [max(0, 1 - d(p)/m) + alpha exp(-beta d(p))]     over spline samples p
    L_dist = sum |p_{i+1} - p_i|^2 / L0                           (L0: the seed's length)
    L_acc, L_jerk = mean squared magnitudes of the spline's 2nd and 3rd derivatives

d(p) is the distance to the nearest surface, from the mapper's distance field (trilinear between
cell centres, less the cell's half diagonal: a surface may lie anywhere in an obstacle cell).
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CostParams:
    margin_m: float = 0.15  # m = 1.5 r
    alpha: float = 0.01
    beta: float = 2.0
    w_coll: float = 2000.0
    w_dist: float = 1.0
    w_acc: float = 0.5
    w_jerk: float = 0.5


class SurfaceDistanceField:
    """Trilinear samples of a distance field given at cell centres: (distance_m (N,), gradient (N, 3))."""

    def __init__(self, distance_m: np.ndarray, origin_world_m: np.ndarray, cell_size_m: float) -> None:
        self.distance_m = np.asarray(distance_m, np.float64) - cell_size_m * np.sqrt(3) / 2
        self.origin_world_m = np.asarray(origin_world_m, float)
        self.cell_size_m = cell_size_m

    def sample(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        shape = np.array(self.distance_m.shape)
        f = (points - self.origin_world_m) / self.cell_size_m - 0.5  # continuous index of cell centres
        f = np.clip(f, 0.0, shape - 1.000001)
        i0 = np.floor(f).astype(int)
        w = f - i0
        value = np.zeros(len(points))
        gradient = np.zeros((len(points), 3))
        for corner in np.ndindex(2, 2, 2):
            offset = np.array(corner)
            d = self.distance_m[tuple((i0 + offset).T)]
            weights = np.where(offset, w, 1 - w)  # (N, 3)
            value += d * weights.prod(axis=1)
            for axis in range(3):
                others = np.prod(np.delete(weights, axis, axis=1), axis=1)
                gradient[:, axis] += d * others * (1.0 if corner[axis] else -1.0)
        return value, gradient / self.cell_size_m


def collision_terms(distance_m: np.ndarray, params: CostParams) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample L_coll terms and their derivative with respect to d."""
    hinge = np.maximum(0.0, 1.0 - distance_m / params.margin_m)
    decay = params.alpha * np.exp(-params.beta * distance_m)
    slope = np.where(distance_m < params.margin_m, -1.0 / params.margin_m, 0.0) - params.beta * decay
    return hinge + decay, slope


def cost_and_gradient(
    control_points: np.ndarray,
    bases: tuple[np.ndarray, ...],
    field: SurfaceDistanceField,
    params: CostParams,
    seed_length_m: float,
) -> tuple[float, np.ndarray]:
    """J and dJ/dQ for control points Q (n, 3)."""
    b0, _, b2, b3 = bases
    points = b0 @ control_points
    distance, distance_gradient = field.sample(points)
    terms, slope = collision_terms(distance, params)
    steps = np.diff(points, axis=0)
    acceleration, jerk = b2 @ control_points, b3 @ control_points
    n = len(points)
    cost = (
        params.w_coll * terms.sum()
        + params.w_dist * (steps**2).sum() / seed_length_m
        + params.w_acc * (acceleration**2).sum() / n
        + params.w_jerk * (jerk**2).sum() / n
    )
    d_points = params.w_coll * slope[:, None] * distance_gradient
    d_steps = 2 * params.w_dist * steps / seed_length_m
    d_points[1:] += d_steps
    d_points[:-1] -= d_steps
    gradient = b0.T @ d_points + b2.T @ (2 * params.w_acc * acceleration / n) + b3.T @ (2 * params.w_jerk * jerk / n)
    return float(cost), gradient
