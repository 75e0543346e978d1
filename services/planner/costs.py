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
        return _trilinear(
            self.distance_m, np.ascontiguousarray(points, np.float64), self.origin_world_m, self.cell_size_m
        )


@numba.njit(cache=True)
def _trilinear(field, points, origin, cell_size_m):
    """Values and gradients of a field given at cell centres, clamped at the grid's border cells."""
    n = points.shape[0]
    value = np.zeros(n)
    gradient = np.zeros((n, 3))
    shape = field.shape
    for k in range(n):
        i0 = np.empty(3, np.int64)
        w = np.empty(3)
        for a in range(3):
            f = (points[k, a] - origin[a]) / cell_size_m - 0.5
            f = min(max(f, 0.0), shape[a] - 1.000001)
            i0[a] = int(np.floor(f))
            w[a] = f - i0[a]
        x, y, z = i0[0], i0[1], i0[2]
        c000, c100 = field[x, y, z], field[x + 1, y, z]
        c010, c110 = field[x, y + 1, z], field[x + 1, y + 1, z]
        c001, c101 = field[x, y, z + 1], field[x + 1, y, z + 1]
        c011, c111 = field[x, y + 1, z + 1], field[x + 1, y + 1, z + 1]
        wx, wy, wz = w[0], w[1], w[2]
        c00, c10 = c000 + wx * (c100 - c000), c010 + wx * (c110 - c010)
        c01, c11 = c001 + wx * (c101 - c001), c011 + wx * (c111 - c011)
        c0, c1 = c00 + wy * (c10 - c00), c01 + wy * (c11 - c01)
        value[k] = c0 + wz * (c1 - c0)
        dx0 = (c100 - c000) + wy * ((c110 - c010) - (c100 - c000))
        dx1 = (c101 - c001) + wy * ((c111 - c011) - (c101 - c001))
        gradient[k, 0] = (dx0 + wz * (dx1 - dx0)) / cell_size_m
        gradient[k, 1] = ((c10 - c00) + wz * ((c11 - c01) - (c10 - c00))) / cell_size_m
        gradient[k, 2] = (c1 - c0) / cell_size_m
    return value, gradient


def cost_and_gradient(
    control_points: np.ndarray,
    bases: tuple[np.ndarray, ...],
    field: SurfaceDistanceField,
    params: CostParams,
    seed_length_m: float,
) -> tuple[float, np.ndarray]:
    """J and dJ/dQ for control points Q (n, 3)."""
    b0, _, b2, b3 = bases
    return _cost_and_gradient(
        np.ascontiguousarray(control_points, np.float64),
        b0,
        b2,
        b3,
        field.distance_m,
        field.origin_world_m,
        field.cell_size_m,
        np.array(
            [params.margin_m, params.alpha, params.beta, params.w_coll, params.w_dist, params.w_acc, params.w_jerk]
        ),
        seed_length_m,
    )


@numba.njit(cache=True)
def _cost_and_gradient(q, b0, b2, b3, field, origin, cell_size_m, weights, seed_length_m):
    margin_m, alpha, beta, w_coll, w_dist, w_acc, w_jerk = weights
    points = b0 @ q
    acceleration = b2 @ q
    jerk = b3 @ q
    distance, distance_gradient = _trilinear(field, points, origin, cell_size_m)
    n = points.shape[0]
    d_points = np.zeros_like(points)
    cost = 0.0
    for k in range(n):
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
    cost += (w_acc * (acceleration * acceleration).sum() + w_jerk * (jerk * jerk).sum()) / n
    gradient = b0.T @ d_points + b2.T @ (2.0 * w_acc / n * acceleration) + b3.T @ (2.0 * w_jerk / n * jerk)
    return cost, gradient
