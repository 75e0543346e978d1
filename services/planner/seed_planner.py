"""The `astar-seed` planner: DESIGN.md "Planning" steps 1-3 and 5 without the B-spline
optimisation of step 4 (issue 5). Replies name it as `astar-seed`, never as the optimiser.

1. the inflated occupancy grid (grid.py);
2. start and goal projected to the nearest free cell (an object goal in `approach` mode goes
   instead to the reachable free cell nearest the object's box, facing its centre, on the robot's
   side, so the path never enters the safety margin);
3. 26-connected A*, pruned by line of sight;
5. the ends cut back by 1.5 r and joined straight to the exact start and goal;
then resampled and time-parameterised.
"""

from dataclasses import dataclass, field

import numpy as np

from liftnav.geometry import point_to_aabb_distance
from liftnav.polyline import prune_line_of_sight, resample, trim_ends
from services.planner.astar import SearchTimeout, astar
from services.planner.grid import GridParams, InflatedGrid
from services.planner.spline_optimizer import PROFILES, optimise_spline
from services.planner.timing import trapezoidal_times_s

NAME = "astar-seed"


@dataclass(frozen=True)
class PlannerParams:
    grid: GridParams = field(default_factory=GridParams)
    max_projection_m: float = 1.0  # farther than this from free space, a start or goal is blocked
    approach_max_m: float = 1.5  # an approach point must lie this close to the object's box
    output_spacing_m: float = 0.05
    v_max_mps: float = 1.0
    a_max_mps2: float = 1.0
    profile: str = NAME  # or a B-spline profile of spline_optimizer.PROFILES: "fast", "paper"


class PlanFailure(Exception):
    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason, self.message = reason, message


@dataclass
class PlannedPath:
    points_world_m: np.ndarray  # (N, 3)
    times_s: np.ndarray  # (N,)
    goal_world_m: np.ndarray  # (3,) the goal actually planned to
    planner: str = NAME  # the profile whose path this is


def _project(grid: InflatedGrid, point: np.ndarray, params: PlannerParams, what: str, reason: str):
    cell = grid.nearest_free(grid.cell_of(point))
    if cell is None or np.linalg.norm(grid.centres(np.array(cell)) - point) > params.max_projection_m:
        raise PlanFailure(
            reason,
            f"the {what} {np.round(point, 2).tolist()} has no free space within "
            f"{params.max_projection_m} m in the current map",
        )
    return cell


def plan_path(
    grid: InflatedGrid,
    start_world_m,
    goal_world_m,
    *,
    params: PlannerParams,
    goal_box_world_m: tuple[np.ndarray, np.ndarray] | None = None,
    deadline_s: float | None = None,
) -> PlannedPath:
    """Raises PlanFailure with a reason code when there is no path."""
    start = np.asarray(start_world_m, float)
    goal = np.asarray(goal_world_m, float)
    start_cell = _project(grid, start, params, "start", "start_blocked")
    reachable = grid.reachable_from(start_cell)
    if goal_box_world_m is not None:
        centres = grid.centres(reachable)
        distance = point_to_aabb_distance(centres, *goal_box_world_m)
        nearest_m = float(distance.min())
        if nearest_m > params.approach_max_m:
            raise PlanFailure(
                "goal_unreachable",
                f"no free point reachable from the start lies within "
                f"{params.approach_max_m} m of the object (nearest: {nearest_m:.2f} m)",
            )
        # Among the cells (nearly) nearest the box, the one facing its centre (in front of a tv,
        # not at its corner); among those, the one on the robot's side.
        candidates = np.flatnonzero(distance <= nearest_m + grid.cell_size_m)
        to_centre_cells = np.round(np.linalg.norm(centres[candidates] - goal, axis=1) / grid.cell_size_m)
        to_start_m = np.linalg.norm(centres[candidates] - start, axis=1)
        best = int(candidates[np.lexsort((to_start_m, to_centre_cells))[0]])
        goal_cell, goal = tuple(int(c) for c in reachable[best]), centres[best]
    else:
        goal_cell = _project(grid, goal, params, "goal", "goal_blocked")
    try:
        cells = astar(grid.blocked, start_cell, goal_cell, deadline_s=deadline_s)
    except SearchTimeout as exc:
        raise PlanFailure("timeout", f"the search ran out of its time budget: {exc}") from None
    if cells is None:
        raise PlanFailure(
            "goal_unreachable", "no collision-free path connects the start to the goal in the current map"
        )
    skeleton = prune_line_of_sight(grid.centres(np.array(cells)), grid.segment_is_free)
    planner, inner = NAME, trim_ends(skeleton, params.grid.inflation_m)
    if params.profile in PROFILES:
        planner, inner = _optimised(grid, np.vstack([start, skeleton, goal]), inner, params, deadline_s)
    points = resample(np.vstack([start, inner, goal]), params.output_spacing_m)
    times = trapezoidal_times_s(points, v_max_mps=params.v_max_mps, a_max_mps2=params.a_max_mps2)
    return PlannedPath(points, times, goal, planner)


def _optimised(
    grid: InflatedGrid, seed: np.ndarray, seed_inner: np.ndarray, params: PlannerParams, deadline_s: float | None
) -> tuple[str, np.ndarray]:
    """(planner name, trimmed path) of the B-spline profile (step 4), or of the A* seed when the
    optimised spline comes closer than the robot radius to a surface (the reply says so)."""
    profile = PROFILES[params.profile]
    _, samples = optimise_spline(seed, grid.surface_distance, profile, deadline_s=deadline_s)
    inner = trim_ends(samples, params.grid.inflation_m)
    clearance_m = grid.surface_distance.sample(resample(inner, grid.cell_size_m / 2))[0].min()
    if clearance_m < params.grid.robot_radius_m:
        return f"{NAME} (the {profile.name} spline came {clearance_m:.2f} m from a surface)", seed_inner
    return profile.name, inner
