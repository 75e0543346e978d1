"""Euclidean distance fields of planning grids, recomputed only around what changed.

The field is clamped at max_distance_m. A change of the obstacles inside a box B can alter the
clamped distance only of cells within max_distance_m of B (region R), and those distances
depend only on obstacles within max_distance_m of R: so an exact EDT over the window
B + 2 * max_distance_m, kept on R, updates the field exactly (tests/unit/test_distance_field.py).

The transform is compiled: Felzenszwalb and Huttenlocher's separable exact squared EDT
("Distance Transforms of Sampled Functions", Theory of Computing 8, 2012), in parallel over the
lines of each axis, its values capped just above the clamp (a larger value cannot come under the
clamp again, so the cap changes no clamped result), lines that stay as they are (all inside
obstacles, or all far from them) skipped. On a 244 x 244 x 62 window it took 103 ms where scipy's
`distance_transform_edt`, which computes a feature transform (indices) it then throws away, took
622 ms (the EDT was most of a floor's grid update).
"""

import numpy as np

from liftnav.compiled import numba


@numba.njit(cache=True, inline="always")
def _lower_envelope(f, n, out, vertex, bound):
    """out[q] = min_p (q - p)^2 + f[p] over the n samples of f (the 1-D squared transform)."""
    k = 0
    vertex[0] = 0
    bound[0], bound[1] = -np.inf, np.inf
    for q in range(1, n):
        while True:
            p = vertex[k]
            s = ((f[q] + q * q) - (f[p] + p * p)) / (2.0 * (q - p))
            if s <= bound[k]:
                k -= 1  # bound[0] is -inf: never below 0
            else:
                break
        k += 1
        vertex[k] = q
        bound[k], bound[k + 1] = s, np.inf
    k = 0
    for q in range(n):
        while bound[k + 1] < q:
            k += 1
        d = q - vertex[k]
        out[q] = d * d + f[vertex[k]]


@numba.njit(cache=True, parallel=True)
def _squared_distance_cells(obstacle, cap, keep_lo, keep_hi):
    """(nx, ny, nz) float32 squared distance in cells to the nearest obstacle, at most cap, exact
    in the box [keep_lo, keep_hi) (elsewhere partial): each pass runs only on the lines that the
    later passes read inside that box (the y pass on its z range, the x pass on its y and z range)."""
    nx, ny, nz = obstacle.shape
    jlo, jhi, klo, khi = keep_lo[1], keep_hi[1], keep_lo[2], keep_hi[2]
    squared = np.empty((nx, ny, nz), np.float32)
    for i in numba.prange(nx):  # along z, then y, within one x slab (contiguous: in cache)
        f, out = np.empty(ny), np.empty(ny)
        vertex, bound = np.empty(ny, np.int64), np.empty(ny + 1)
        for j in range(ny):  # z: the nearest obstacle of the line, two sweeps
            last = -1e9
            for k in range(nz):
                if obstacle[i, j, k]:
                    last = k
                squared[i, j, k] = k - last
            last = 1e9
            for k in range(nz - 1, -1, -1):
                if obstacle[i, j, k]:
                    last = k
                d = min(squared[i, j, k], last - k)
                squared[i, j, k] = min(d * d, cap)
        for k in range(klo, khi):
            if _gather_is_flat(squared[i, :, k], f, cap):
                continue
            _lower_envelope(f, ny, out, vertex, bound)
            for j in range(ny):
                squared[i, j, k] = min(out[j], cap)
    nk = khi - klo
    for j in numba.prange(jlo, jhi):  # along x: the (nx, nk) slab transposed into a buffer first
        slab = np.empty((nk, nx))
        for i in range(nx):
            for k in range(nk):
                slab[k, i] = squared[i, j, klo + k]
        f, out = np.empty(nx), np.empty(nx)
        vertex, bound = np.empty(nx, np.int64), np.empty(nx + 1)
        for k in range(nk):
            if _gather_is_flat(slab[k], f, cap):
                continue
            _lower_envelope(f, nx, out, vertex, bound)
            for i in range(nx):
                slab[k, i] = min(out[i], cap)
        for i in range(nx):
            for k in range(nk):
                squared[i, j, klo + k] = slab[k, i]
    return squared


@numba.njit(cache=True, inline="always")
def _gather_is_flat(line, f, cap):
    """Copies line into f; True when the transform leaves it as it is (all 0: inside obstacles,
    or all at the cap: far from them)."""
    lowest, highest = cap, 0.0
    for q in range(len(line)):
        f[q] = line[q]
        lowest, highest = min(lowest, f[q]), max(highest, f[q])
    return highest == 0 or lowest >= cap


def distance_to_obstacles_m(
    obstacle: np.ndarray, cell_size_m: float, max_distance_m: float, keep: tuple[slice, ...] | None = None
) -> np.ndarray:
    """(nx, ny, nz) float32 distance from each cell centre to the nearest obstacle cell centre,
    clamped; only the part `keep` (a box of slices, whose distances depend on obstacles all over
    the grid) when given."""
    if obstacle.ndim != 3:
        raise ValueError(f"obstacle must be a 3D grid, got shape {obstacle.shape}")
    keep = keep or tuple(slice(0, n) for n in obstacle.shape)
    if obstacle.size == 0 or not obstacle.any():
        return np.full(obstacle.shape, max_distance_m, np.float32)[keep]
    cap = np.float32((max_distance_m / cell_size_m + 1.0) ** 2)
    keep_lo = np.array([k.indices(n)[0] for k, n in zip(keep, obstacle.shape)], np.int64)
    keep_hi = np.array([k.indices(n)[1] for k, n in zip(keep, obstacle.shape)], np.int64)
    squared = _squared_distance_cells(np.ascontiguousarray(obstacle, dtype=np.bool_), cap, keep_lo, keep_hi)[keep]
    distance = np.sqrt(squared, out=squared)
    distance *= np.float32(cell_size_m)
    return np.minimum(distance, np.float32(max_distance_m), out=distance)


def update_boxes(shape, changed_lo, changed_hi, *, cell_size_m: float, max_distance_m: float):
    """For obstacles changed within cells [changed_lo, changed_hi): (window, region, inner) as tuples
    of slices: the EDT is computed over `window`, and its `inner` part is the new field on `region`."""
    shape = np.asarray(shape)
    margin = int(np.ceil(max_distance_m / cell_size_m)) + 1
    lo, hi = np.asarray(changed_lo), np.asarray(changed_hi)
    region_lo, region_hi = np.maximum(lo - margin, 0), np.minimum(hi + margin, shape)
    window_lo, window_hi = np.maximum(lo - 2 * margin, 0), np.minimum(hi + 2 * margin, shape)
    window = tuple(slice(int(a), int(b)) for a, b in zip(window_lo, window_hi))
    region = tuple(slice(int(a), int(b)) for a, b in zip(region_lo, region_hi))
    inner = tuple(slice(int(a - w), int(b - w)) for a, b, w in zip(region_lo, region_hi, window_lo))
    return window, region, inner


def update_distance_field(
    distance_m: np.ndarray, obstacle_in, changed_lo, changed_hi, *, cell_size_m: float, max_distance_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Updates distance_m in place after the obstacles changed within cells [changed_lo, changed_hi).
    obstacle_in(box) gives the obstacle mask of a box (a tuple of slices). Returns the lower and
    upper cells of the changed box together with the cells whose distance changed (what a
    follower of the map needs: most of the margin around a change keeps its distances)."""
    window, region, inner = update_boxes(
        distance_m.shape, changed_lo, changed_hi, cell_size_m=cell_size_m, max_distance_m=max_distance_m
    )
    updated = distance_to_obstacles_m(obstacle_in(window), cell_size_m, max_distance_m, keep=inner)
    moved = mask_extent(updated != distance_m[region])
    distance_m[region] = updated
    lo, hi = np.asarray(changed_lo), np.asarray(changed_hi)
    if moved is not None:
        region_lo = np.array([r.start for r in region])
        lo, hi = np.minimum(lo, region_lo + moved[0]), np.maximum(hi, region_lo + moved[1])
    return lo, hi


def mask_extent(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Lower (inclusive) and upper (exclusive) cell bounds of the True cells of a 3D mask, or None."""
    bounds = []
    for axis in range(3):
        along = np.flatnonzero(mask.any(axis=tuple(a for a in range(3) if a != axis)))
        if len(along) == 0:
            return None
        bounds.append((along[0], along[-1] + 1))
    return np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])


class SurfaceDistanceField:
    """Trilinear samples of a distance field given at cell centres: (distance_m (N,), gradient (N, 3))."""

    def __init__(self, distance_m: np.ndarray, origin_world_m: np.ndarray, cell_size_m: float) -> None:
        self.distance_m = np.asarray(distance_m, np.float64) - cell_size_m * np.sqrt(3) / 2
        self.origin_world_m = np.asarray(origin_world_m, float)
        self.cell_size_m = cell_size_m

    def sample(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return trilinear(
            self.distance_m, np.ascontiguousarray(points, np.float64), self.origin_world_m, self.cell_size_m
        )


@numba.njit(cache=True)
def trilinear(field, points, origin, cell_size_m):
    """Values and gradients of a field given at cell centres, clamped at the grid's border cells."""
    n = points.shape[0]
    value = np.zeros(n)
    gradient = np.zeros((n, 3))
    shape = field.shape
    for k in range(n):
        fx = min(max((points[k, 0] - origin[0]) / cell_size_m - 0.5, 0.0), shape[0] - 1.000001)
        fy = min(max((points[k, 1] - origin[1]) / cell_size_m - 0.5, 0.0), shape[1] - 1.000001)
        fz = min(max((points[k, 2] - origin[2]) / cell_size_m - 0.5, 0.0), shape[2] - 1.000001)
        x, y, z = int(fx), int(fy), int(fz)
        wx, wy, wz = fx - x, fy - y, fz - z
        c000, c100 = field[x, y, z], field[x + 1, y, z]
        c010, c110 = field[x, y + 1, z], field[x + 1, y + 1, z]
        c001, c101 = field[x, y, z + 1], field[x + 1, y, z + 1]
        c011, c111 = field[x, y + 1, z + 1], field[x + 1, y + 1, z + 1]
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


MAP_RESOLUTION_M = 0.001  # MapSlices carries distances in whole millimetres: a clearance this close to r is r


def keeps_radius(clearance_m: float, robot_radius_m: float) -> bool:
    """Whether a least clearance keeps the robot radius, to the map's millimetre (a start the
    escape accepted at r read back 0.0999 m and failed its own trajectory; the planner's check
    and the gateway's replanning check agree on it)."""
    return clearance_m >= robot_radius_m - MAP_RESOLUTION_M
