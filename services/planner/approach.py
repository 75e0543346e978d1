"""The approach point of an object goal (docs/architecture.md "Planning", the semantic trap): a free cell
near the object's box from outside it and not beneath it (a lifted table's box is its top: the
free space under it is nearest, and no place to go to a table), the one the robot reaches by the
shortest path. A free cell keeps the inflation radius (1.5 r) from every mapped surface: that is
the standoff, so the trajectory never enters the safety margin to reach a centroid inside the
object.

"Near" is within one standoff of the nearest such cell: the nearest alone is often a
pocket the map leaves beside a table's legs, below its top (bench mission's kitchen: from a chair
beside the table the robot dived round the table's end, 2.3 m for what a hop over its edge does
in 0.5 m), and a cell that close to the box is as much at the object as the nearest. Among those,
the shortest path from the robot decides (an A* to the set, geodesic.py): the near side of a
table, over its edge; only the cells with a line of sight to the box (never the far side of the
wall a tv hangs on), and in front of one of its sides or over it where there are such (before a
tv, not diagonally off its corner)."""

import numpy as np

from liftnav.messages import MapSlices
from services.planner.failures import PlanFailure
from services.planner.geodesic import nearest_by_path
from services.planner.grid import InflatedGrid


def approach_cell(grid: InflatedGrid, start_cell, start: np.ndarray, box, centre: np.ndarray, *, approach_max_m: float):
    """(cell, centre) of the free cell near the object's box from outside it and not beneath it
    (a table's underside is no place to stop), in sight of it and facing a side, that the robot
    reaches by the shortest free path from start_cell. Only the cells within approach_max_m of the
    box are looked at."""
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
    facing = (gaps[0][:, None, None] == 0) | (gaps[1][None, :, None] == 0)  # in front of a side, or over it
    if (usable & facing).any():  # not diagonally off a corner (a tv is gone to from the front)
        usable &= facing
    if not usable.any():
        raise PlanFailure(
            "goal_unreachable",
            f"no free point reachable from the start lies within {approach_max_m} m of the object",
        )
    band_m = float(distance[usable].max())
    offset = np.array([w.start for w in window], np.int64)
    box_cells = ((np.stack([lo_m, hi_m]) - grid.origin_world_m) / grid.cell_size_m - 0.5).astype(np.float64)
    cell = nearest_by_path(grid.blocked, start_cell, usable, offset, box_cells, band_m / grid.cell_size_m)
    if cell is None:  # the components said reachable: only a bug gets here
        raise PlanFailure("goal_unreachable", "no free path from the start reaches a point near the object")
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
