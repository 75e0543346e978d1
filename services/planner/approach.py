"""The approach point of an object goal (DESIGN.md "Planning", the semantic trap): a free cell
near the object's box from outside it and not beneath it (a lifted table's box is its top: the
free space under it is nearest, and no place to go to a table), the one the robot reaches by the
shortest path. A free cell keeps the inflation radius (1.5 r) from every mapped surface: that is
the standoff, so the trajectory never enters the safety margin to reach a centroid inside the
object.

"Near" is within one standoff of the nearest such cell: the nearest alone is often a
pocket the map leaves beside a table's legs, below its top (bench mission's kitchen: from a chair
beside the table the robot dived round the table's end, 2.3 m for what a hop over its edge does
in 0.5 m), and a cell that close to the box is as much at the object as the nearest. Among those,
the shortest path from the robot decides (an A* to the set, over the 26-connected free cells, its
heuristic the distance to the box less the band): the side of a tv the robot comes from, the near
edge of a table; and only the cells with a line of sight to the box: never the far side of the
wall a tv hangs on."""

import heapq

import numpy as np

from liftnav.compiled import numba
from liftnav.messages import MapSlices
from services.planner.failures import PlanFailure
from services.planner.grid import InflatedGrid


def approach_cell(grid: InflatedGrid, start_cell, start: np.ndarray, box, centre: np.ndarray, *, approach_max_m: float):
    """(cell, centre) of the free cell near the object's box from outside it and not beneath it
    (a table's underside is no place to stop) that the robot reaches by the shortest free path from
    start_cell. Only the cells within approach_max_m of the box are looked at."""
    lo_m, hi_m = np.asarray(box[0], float), np.asarray(box[1], float)
    lo = np.clip(np.floor((lo_m - approach_max_m - grid.origin_world_m) / grid.cell_size_m), 0, grid.shape)
    hi = np.clip(np.ceil((hi_m + approach_max_m - grid.origin_world_m) / grid.cell_size_m) + 1, 0, grid.shape)
    window = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
    axes = [grid.centres(np.stack([np.arange(w.start, w.stop)] * 3, axis=1))[:, a] for a, w in enumerate(window)]
    gaps = [np.maximum(np.maximum(lo_m[a] - x, x - hi_m[a]), 0.0) for a, x in enumerate(axes)]
    distance = np.sqrt(gaps[0][:, None, None] ** 2 + gaps[1][None, :, None] ** 2 + gaps[2][None, None, :] ** 2)
    beneath = (gaps[0][:, None, None] == 0) & (gaps[1][None, :, None] == 0) & (axes[2][None, None, :] < lo_m[2])
    usable = (grid.components[window] == grid.components[start_cell]) & (distance >= grid.cell_size_m / 2) & ~beneath
    usable &= distance <= approach_max_m
    usable &= distance <= distance[usable].min(initial=np.inf) + grid.inflation_m
    in_sight = _in_sight(grid, np.argwhere(usable) + [w.start for w in window], lo_m, hi_m)
    if in_sight.any():  # none: the box is walled in by the map, any cell near it is as good
        usable[usable] = in_sight
    if not usable.any():
        raise PlanFailure(
            "goal_unreachable",
            f"no free point reachable from the start lies within {approach_max_m} m of the object",
        )
    band_m = float(distance[usable].max())
    offset = np.array([w.start for w in window], np.int64)
    box_cells = ((np.stack([lo_m, hi_m]) - grid.origin_world_m) / grid.cell_size_m - 0.5).astype(np.float64)
    cell = _nearest_by_path(grid.blocked, np.asarray(start_cell, np.int64), usable, offset, box_cells,
                            band_m / grid.cell_size_m)  # fmt: skip
    if cell[0] < 0:  # the components said reachable: only a bug gets here
        raise PlanFailure("goal_unreachable", "no free path from the start reaches a point near the object")
    cell = tuple(int(c) for c in cell)
    return cell, grid.centres(np.array([cell]))[0]


def _in_sight(grid: InflatedGrid, cells: np.ndarray, lo_m: np.ndarray, hi_m: np.ndarray) -> np.ndarray:
    """(N,) bool: the straight line from each cell's centre to the nearest point of the box crosses
    no occupied cell before it is within a cell of the box (the band would otherwise reach through
    a wall: a tv's box on a 10 cm wall lies 0.25 m from the free cells behind it)."""
    centres = grid.centres(cells)
    nearest = np.clip(centres, lo_m, hi_m)
    length_m = np.linalg.norm(nearest - centres, axis=1)
    fractions = np.linspace(0.0, 1.0, int(np.ceil(length_m.max(initial=0.0) / (grid.cell_size_m / 2))) + 2)
    points = centres[:, None] + fractions[None, :, None] * (nearest - centres)[:, None]
    near_box = (fractions[None, :] * length_m[:, None]) > length_m[:, None] - grid.cell_size_m
    index = np.floor((points - grid.origin_world_m) / grid.cell_size_m).astype(int)
    index = np.clip(index, 0, np.array(grid.shape) - 1)
    occupied = grid.states[index[..., 0], index[..., 1], index[..., 2]] == MapSlices.OCCUPIED
    return ~np.any(occupied & ~near_box, axis=1)


@numba.njit(cache=True)
def _nearest_by_path(blocked, start, targets, offset, box_cells, band_cells):
    """The target cell (targets: a mask over the window at `offset`) the shortest 26-connected
    free path from start reaches first; (-1, -1, -1) when none. A* whose heuristic, the distance
    in cells to the box (box_cells: its corners in cell-centre coordinates) less band_cells, is
    admissible and consistent (every target lies within band_cells of the box; the distance to a
    box changes by no more than a step)."""
    nx, ny, nz = blocked.shape
    wx, wy, wz = targets.shape
    cost = np.full(blocked.shape, np.inf)
    steps = np.array([1.0, np.sqrt(2.0), np.sqrt(3.0)])
    cost[start[0], start[1], start[2]] = 0.0
    heap = [(_to_box(start[0], start[1], start[2], box_cells, band_cells), 0.0, start[0], start[1], start[2])]
    while heap:
        _, g, x, y, z = heapq.heappop(heap)
        if g > cost[x, y, z]:
            continue
        u, v, w = x - offset[0], y - offset[1], z - offset[2]
        if 0 <= u < wx and 0 <= v < wy and 0 <= w < wz and targets[u, v, w]:
            return np.array([x, y, z], np.int64)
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
    return np.array([-1, -1, -1], np.int64)


@numba.njit(cache=True, inline="always")
def _to_box(x, y, z, box_cells, band_cells):
    gap = 0.0
    for axis, value in enumerate((x, y, z)):
        outside = max(box_cells[0, axis] - value, value - box_cells[1, axis], 0.0)
        gap += outside * outside
    return max(np.sqrt(gap) - band_cells, 0.0)
