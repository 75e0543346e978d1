"""Starting inside the inflation layer (DESIGN.md "Planning").

A robot stands where it is: often closer than the inflation radius (1.5 r) to something, and
the mapper's body clearing leaves it a bubble of about that radius. The paper projects such a
start to the nearest free cell, which may lie behind an obstacle; instead the path leaves the
start through cells that keep at least the robot radius r from every surface (the robot fits
there, without the margin) to a free cell, chosen nearest along start -> cell -> goal so the way
out heads towards the goal. A start closer than r to a surface is blocked: the robot cannot be
there as the map says.
"""

import numpy as np
from scipy import ndimage

from services.planner.astar import astar
from services.planner.grid import InflatedGrid


def escape_path(
    grid: InflatedGrid,
    start_world_m: np.ndarray,
    toward_world_m: np.ndarray,
    *,
    robot_radius_m: float,
    max_distance_m: float,
    component: int | None = None,
) -> np.ndarray | None:
    """(K, 3) cell centres from the start's cell to a free cell (the last one), through cells at
    least robot_radius_m from every surface, within max_distance_m of the start; in the free
    region `component` when given. None when there is no such way out."""
    start_cell = np.array(grid.cell_of(start_world_m))
    reach = int(np.ceil(max_distance_m / grid.cell_size_m))
    lo = np.maximum(start_cell - reach, 0)
    hi = np.minimum(start_cell + reach + 1, grid.shape)
    window = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
    local_start = tuple(int(c) for c in start_cell - lo)
    fits = grid.surface_distance.distance_m[window] >= robot_radius_m  # the robot fits, without the margin
    fits[local_start] = True
    labels, _ = ndimage.label(fits, structure=np.ones((3, 3, 3), bool))
    region = labels == labels[local_start]
    exits = region & ~grid.blocked[window]
    if component is not None:
        exits &= grid.components[window] == component
    cells = np.argwhere(exits)
    if len(cells) == 0:
        return None
    centres = grid.centres(cells + lo)
    cost = np.linalg.norm(centres - start_world_m, axis=1) + np.linalg.norm(centres - toward_world_m, axis=1)
    target = tuple(int(c) for c in cells[int(np.argmin(cost))])
    path = astar(np.ascontiguousarray(~region), local_start, target)
    return None if path is None else grid.centres(path + lo)
