"""Shortest free paths on the inflated grid from one cell, 26-connected (steps of 1, sqrt 2,
sqrt 3 cells): to every cell (Dijkstra: exploration's frontiers and viewpoints, bench mission's
ground truth), or to the nearest of a set of cells near a box (A*: the approach point), whose
heuristic, the distance to the box less the band the set lies within, is admissible and
consistent (the distance to a box changes by no more than a step)."""

import heapq

import numpy as np

from liftnav.compiled import numba

_NO_TARGETS = np.zeros((1, 1, 1), np.bool_)
_NO_BOX = np.zeros((2, 3))


def geodesic_distance_m(blocked: np.ndarray, start_cell: tuple[int, int, int], cell_size_m: float) -> np.ndarray:
    """(nx, ny, nz) float64: the shortest path through free cells from start_cell, inf where none reaches."""
    start = np.asarray(start_cell, np.int64)
    cost, _ = _shortest(blocked, start, _NO_TARGETS, np.zeros(3, np.int64), _NO_BOX, np.inf)
    return cost * cell_size_m


def nearest_by_path(blocked, start_cell, targets: np.ndarray, offset, box_cells: np.ndarray, band_cells: float):
    """The cell of `targets` (a mask over the window of the grid at `offset`) the shortest path from
    start_cell reaches first, or None; box_cells: the box's corners in cell-centre coordinates,
    every target within band_cells of it."""
    start, offset = np.asarray(start_cell, np.int64), np.asarray(offset, np.int64)
    _, found = _shortest(blocked, start, targets, offset, np.asarray(box_cells, np.float64), float(band_cells))
    return None if found[0] < 0 else tuple(int(c) for c in found)


@numba.njit(cache=True)
def _shortest(blocked, start, targets, offset, box_cells, band_cells):
    """(path lengths in cells, the first target settled or (-1, -1, -1)). With no targets it runs
    to the end (band_cells inf: no heuristic)."""
    nx, ny, nz = blocked.shape
    wx, wy, wz = targets.shape
    cost = np.full(blocked.shape, np.inf)
    found = np.array([-1, -1, -1], np.int64)
    if blocked[start[0], start[1], start[2]]:
        return cost, found
    steps = np.array([1.0, np.sqrt(2.0), np.sqrt(3.0)])
    cost[start[0], start[1], start[2]] = 0.0
    heap = [(_to_box(start[0], start[1], start[2], box_cells, band_cells), 0.0, start[0], start[1], start[2])]
    while heap:
        _, g, x, y, z = heapq.heappop(heap)
        if g > cost[x, y, z]:
            continue
        u, v, w = x - offset[0], y - offset[1], z - offset[2]
        if 0 <= u < wx and 0 <= v < wy and 0 <= w < wz and targets[u, v, w]:
            found[0], found[1], found[2] = x, y, z
            return cost, found
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                for dz in range(-1, 2):
                    axes = abs(dx) + abs(dy) + abs(dz)
                    if axes == 0:
                        continue
                    a, b, c = x + dx, y + dy, z + dz
                    if a < 0 or b < 0 or c < 0 or a >= nx or b >= ny or c >= nz or blocked[a, b, c]:
                        continue
                    candidate = g + steps[axes - 1]
                    if candidate < cost[a, b, c]:
                        cost[a, b, c] = candidate
                        heapq.heappush(heap, (candidate + _to_box(a, b, c, box_cells, band_cells), candidate, a, b, c))
    return cost, found


@numba.njit(cache=True, inline="always")
def _to_box(x, y, z, box_cells, band_cells):
    gap = 0.0
    for axis, value in enumerate((x, y, z)):
        outside = max(box_cells[0, axis] - value, value - box_cells[1, axis], 0.0)
        gap += outside * outside
    return max(np.sqrt(gap) - band_cells, 0.0)
