"""Starting inside the inflation layer (docs/architecture.md "Planning").

A robot stands where it is: often closer than the inflation radius (1.5 r) to something, and
the mapper's body clearing leaves it a bubble of about that radius. The paper projects such a
start to the nearest free cell, which may lie behind an obstacle; instead the path leaves the
start through cells that keep at least the robot radius r from every surface (the robot fits
there, without the margin) to a free cell, chosen nearest along start -> cell -> goal so the way
out heads towards the goal. That way out is flown as a polyline, pruned where a straight segment
keeps r, and the spline starts where it ends: the channels out of a camera's unseen
surroundings can be narrower than a degree-8 spline can follow (the maze world's last pose: 5
of 28 plans fell back to the A* seed when the spline began at the exact start). A start closer
than r to a surface is blocked: the robot cannot be there as the map says.
"""

import numpy as np
from scipy import ndimage

from liftnav.distance_field import keeps_radius
from liftnav.polyline import resample
from services.planner.astar import astar
from services.planner.failures import PlanFailure
from services.planner.grid import InflatedGrid

# Slacks over r tried in turn: the way out keeps the most clearance it can (a bottleneck path), so
# the segments between neighbouring cells (diagonals interpolate over other cells) stay above r.
FIT_SLACKS_M = (0.05, 0.03, 0.02, 0.01, 0.005, 0.0)


def escape_path(
    grid: InflatedGrid,
    start_world_m: np.ndarray,
    toward_world_m: np.ndarray,
    *,
    robot_radius_m: float,
    max_distance_m: float,
    component: int | None = None,
    avoid_components: tuple[int, ...] = (),
) -> np.ndarray | None:
    """(K, 3) the way out: the start, then cell centres through cells at least robot_radius_m from
    every surface to a free cell (the last point), pruned by prune_keeping; within max_distance_m
    of the start, into the free region `component` when given, or any but `avoid_components`. None
    when there is no way out."""
    start_cell = np.array(grid.cell_of(start_world_m))
    reach = int(np.ceil(max_distance_m / grid.cell_size_m))
    lo = np.maximum(start_cell - reach, 0)
    hi = np.minimum(start_cell + reach + 1, grid.shape)
    window = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
    local_start = tuple(int(c) for c in start_cell - lo)
    # Where the robot fits, without the margin, with as much slack as a way out allows.
    for slack_m in FIT_SLACKS_M:
        fits = grid.surface_distance.distance_m[window] >= robot_radius_m + slack_m
        fits[local_start] = True
        labels, _ = ndimage.label(fits, structure=np.ones((3, 3, 3), bool))
        region = labels == labels[local_start]
        exits = region & ~grid.blocked[window]
        if component is not None:
            exits &= grid.components[window] == component
        if avoid_components:
            exits &= ~np.isin(grid.components[window], avoid_components)
        cells = np.argwhere(exits)
        if len(cells):
            break
    else:
        return None
    centres = grid.centres(cells + lo)
    cost = np.linalg.norm(centres - start_world_m, axis=1) + np.linalg.norm(centres - toward_world_m, axis=1)
    target = tuple(int(c) for c in cells[int(np.argmin(cost))])
    path = astar(np.ascontiguousarray(~region), local_start, target)
    if path is None:
        return None
    return prune_keeping(grid, np.vstack([start_world_m, grid.centres(path + lo)[1:]]), robot_radius_m)


def prune_keeping(grid: InflatedGrid, points_world_m: np.ndarray, clearance_m: float) -> np.ndarray:
    """The polyline without the points a straight segment keeping clearance_m from the map can skip
    (greedy from the first point, as InflatedGrid.prune_line_of_sight does on free cells)."""
    kept = [0]
    while kept[-1] < len(points_world_m) - 1:
        i = kept[-1]
        j = len(points_world_m) - 1
        while j > i + 1 and not _segment_keeps(grid, points_world_m[i], points_world_m[j], clearance_m):
            j -= 1
        kept.append(j)
    return points_world_m[kept]


def _segment_keeps(grid: InflatedGrid, a: np.ndarray, b: np.ndarray, clearance_m: float) -> bool:
    points = resample(np.vstack([a, b]), grid.cell_size_m / 4)
    return bool(grid.surface_distance.sample(points)[0].min() >= clearance_m)


def start_way_out(
    grid: InflatedGrid,
    start: np.ndarray,
    toward: np.ndarray,
    *,
    robot_radius_m: float,
    inflation_m: float,
    escape_max_m: float,
    component: int | None = None,
    avoid_components: tuple[int, ...] = (),
) -> np.ndarray:
    """(K, 3) the way out of the inflation layer (escape_path), the start first and a free cell's
    centre last; just the start when its cell is free and in the free region `component` (when
    given) and not in `avoid_components`. A free start cell can be a pocket of its own: the bubble
    the body clearing leaves where the camera never looked around itself (the hall's last pose:
    6 free cells, cut off from the room by the margin around unseen space); the way out leaves it
    as from the margin. PlanFailure start_blocked when the start is within robot_radius_m of a
    surface or has no way out, goal_unreachable when the way out leads only into other free
    regions than `component`."""
    region = int(grid.components[grid.cell_of(start)])  # 0 where blocked
    if region and region not in avoid_components and (component is None or region == component):
        return start[None]
    clearance_m = float(grid.surface_distance.sample(start[None])[0][0])
    if not keeps_radius(clearance_m, robot_radius_m):  # to the map's millimetre, as the trajectory's check
        raise PlanFailure(
            "start_blocked",
            f"the start {np.round(start, 2).tolist()} is {max(clearance_m, 0.0):.3f} m from a mapped surface or "
            f"unknown space, closer than the robot radius {robot_radius_m} m",
        )
    reach = dict(robot_radius_m=robot_radius_m, max_distance_m=escape_max_m, avoid_components=avoid_components)
    way_out = escape_path(grid, start, toward, component=component, **reach)
    if way_out is not None:
        return way_out
    if component is not None and escape_path(grid, start, toward, **reach) is not None:
        raise PlanFailure(
            "goal_unreachable",
            f"the goal {np.round(toward, 2).tolist()} lies in free space that no free path connects to the "
            "start in the current map",
        )
    raise PlanFailure(
        "start_blocked",
        f"the start {np.round(start, 2).tolist()} is {clearance_m:.2f} m from a surface, but no way out of the "
        f"{inflation_m:.2f} m safety margin within {escape_max_m} m keeps the robot radius {robot_radius_m} m",
    )
