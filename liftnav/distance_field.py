"""Euclidean distance fields of planning grids, recomputed only around what changed.

The field is clamped at max_distance_m. A change of the obstacles inside a box B can alter the
clamped distance only of cells within max_distance_m of B (region R), and those distances
depend only on obstacles within max_distance_m of R: so an exact EDT over the window
B + 2 * max_distance_m, kept on R, updates the field exactly (tests/unit/test_distance_field.py).
"""

import numpy as np
from scipy import ndimage


def distance_to_obstacles_m(obstacle: np.ndarray, cell_size_m: float, max_distance_m: float) -> np.ndarray:
    """(nx, ny, nz) float32 distance from each cell centre to the nearest obstacle cell centre, clamped."""
    if not obstacle.any():
        return np.full(obstacle.shape, max_distance_m, np.float32)
    distance = ndimage.distance_transform_edt(~obstacle) * cell_size_m
    return np.minimum(distance, max_distance_m).astype(np.float32)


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
) -> None:
    """Updates distance_m in place after the obstacles changed within cells [changed_lo, changed_hi).
    obstacle_in(box) gives the obstacle mask of a box (a tuple of slices)."""
    window, region, inner = update_boxes(
        distance_m.shape, changed_lo, changed_hi, cell_size_m=cell_size_m, max_distance_m=max_distance_m
    )
    distance_m[region] = distance_to_obstacles_m(obstacle_in(window), cell_size_m, max_distance_m)[inner]
