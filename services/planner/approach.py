"""The approach point of an object goal (DESIGN.md "Planning", the semantic trap): the reachable
free cell nearest the object's box from outside it and not beneath it (a lifted table's box is
its top: the free space under it is nearest, and no place to go to a table), at the robot's
height where it can be, facing its centre, on the robot's side. A free
cell keeps the inflation radius (1.5 r) from every mapped surface: that is the standoff, so the
trajectory never enters the safety margin to reach a centroid inside the object."""

import numpy as np

from services.planner.failures import PlanFailure
from services.planner.grid import InflatedGrid


def approach_cell(grid: InflatedGrid, start_cell, start: np.ndarray, box, centre: np.ndarray, *, approach_max_m: float):
    """(cell, centre) of the free cell nearest the object's box from outside it and not beneath
    it (a table's underside is no place to stop), reachable from the start, at the robot's height
    where it can be, facing the box's centre, on the robot's side. Only the cells within
    approach_max_m of the box are looked at."""
    lo_m, hi_m = np.asarray(box[0], float), np.asarray(box[1], float)
    lo = np.clip(np.floor((lo_m - approach_max_m - grid.origin_world_m) / grid.cell_size_m), 0, grid.shape)
    hi = np.clip(np.ceil((hi_m + approach_max_m - grid.origin_world_m) / grid.cell_size_m) + 1, 0, grid.shape)
    window = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
    axes = [grid.centres(np.stack([np.arange(w.start, w.stop)] * 3, axis=1))[:, a] for a, w in enumerate(window)]
    gaps = [np.maximum(np.maximum(lo_m[a] - x, x - hi_m[a]), 0.0) for a, x in enumerate(axes)]
    distance = np.sqrt(gaps[0][:, None, None] ** 2 + gaps[1][None, :, None] ** 2 + gaps[2][None, None, :] ** 2)
    beneath = (gaps[0][:, None, None] == 0) & (gaps[1][None, :, None] == 0) & (axes[2][None, None, :] < lo_m[2])
    usable = (grid.components[window] == grid.components[start_cell]) & (distance >= grid.cell_size_m / 2) & ~beneath
    if not usable.any():
        raise PlanFailure(
            "goal_unreachable",
            f"no free point reachable from the start lies within {approach_max_m} m of the object",
        )
    cells = np.argwhere(usable)
    distance = distance[usable]
    nearest_m = float(distance.min())
    # Among the cells (nearly) nearest the box, those at the robot's height (no climb or dive to
    # reach it: over a table rather than down among its legs), then the one facing its centre
    # across (in front of a tv, not at its corner); among those, the one on the robot's side.
    candidates = np.flatnonzero(distance <= nearest_m + grid.cell_size_m)
    cells = cells[candidates] + [w.start for w in window]
    centres = grid.centres(cells)
    climb_cells = np.round(np.abs(centres[:, 2] - start[2]) / grid.cell_size_m)
    to_centre_cells = np.round(np.linalg.norm((centres - centre)[:, :2], axis=1) / grid.cell_size_m)
    to_start_m = np.linalg.norm(centres - start, axis=1)
    best = int(np.lexsort((to_start_m, to_centre_cells, climb_cells))[0])
    return tuple(int(c) for c in cells[best]), centres[best]
