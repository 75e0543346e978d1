"""The planning pipeline (docs/architecture.md "Planning", paper III-B), one query at a time:

1. the inflated occupancy grid (grid.py);
2. a start inside the inflation layer but at least r from every surface is planned out of
   through cells where the robot fits (escape.py; the `paper` profile projects it to the nearest
   free cell instead), a start closer than r is blocked; the goal is projected to the nearest
   free cell; an object goal in `approach` mode goes
   instead to the reachable free cell nearest the object's box (a free cell keeps the inflation
   radius, 1.5 r, from every mapped surface: that is the standoff), facing its centre, on the
   robot's side, so the trajectory never enters the safety margin;
3. 26-connected A* between them (astar.py), its path resampled into the control points;
4. the degree-8 B-spline optimised by the profile's optimiser (spline_optimizer.py), the first
   and last control points fixed at the exact start and goal;
5. the spline cut back by 1.5 r at both ends and joined straight to the exact start and goal;
then timed time-optimally under v_max and a_max (timing.py, time_optimal.py), and checked: its
clearance from the map along the whole trajectory, every <= 2 cm (`min_clearance_m`; `verified`
when it keeps the robot radius).

Near surfaces the robot slows: closer than SLOW_WITHIN_R radii its speed is capped, down to
SLOW_MPS at the robot radius, so that a surface the map places a cell or two off (a thin
partition's edge, first seen edge-on) is found while the robot can still brake or turn from it.

A robot replanned in motion (a start velocity v) first carries on straight along v for its
braking distance |v|^2 / (2 a_max) (CARRY_MARGIN more): whatever the new path does, the robot
can follow it from its speed, slowing into the turn onto it within a_max; the trajectory is timed
from that speed. An exploration's plan (plan_exploration) goes to the first frontier's viewpoint
it reaches (frontiers.py).

Steps 4 and 5 are the profile's (profiles.py): `astar-seed` answers with the A* path pruned by
line of sight, its ends as in 5. A plan query names its goal as a point or as an object of the
robot's registry (resolve_goal).
"""

import time
from dataclasses import dataclass, field

import numpy as np

from liftnav.distance_field import keeps_radius
from liftnav.messages import MapSlices, ObjectInstance, PlanRequest
from liftnav.robot_description import RobotDescription
from services.planner.approach import approach_cell
from services.planner.astar import SearchTimeout, astar
from services.planner.escape import start_way_out
from services.planner.failures import PlanFailure
from services.planner.frontiers import Frontier, explored_m3, find_frontiers
from services.planner.geodesic import geodesic_distance_m
from services.planner.grid import GridParams, InflatedGrid
from services.planner.profiles import PROFILES, PlannerProfile, profile_named
from services.planner.time_optimal import time_optimal_times_s
from services.planner.trajectory import PathJob, PlannedPath, trajectory_clearance_m

__all__ = ["PlanFailure", "PlannedPath", "PlannerParams", "plan_exploration", "plan_path", "resolve_goal", "warm_up"]
MAX_POCKETS = 3  # free regions around the start tried in turn for an object's approach point
MOVING_MPS = 0.05  # a start slower than this is planned from rest
CARRY_MARGIN = 1.1  # the straight carry-on of a moving start: its braking distance times this
CARRY_SPACING_M = 0.02
SLOW_WITHIN_R = 2.0  # closer to a surface than this many robot radii, the speed is capped ...
SLOW_MPS = 0.3  # ... down to this at the robot radius (braking from it takes 4.5 cm at 1 m/s^2)
MAX_FRONTIER_TRIES = 4  # frontiers planned to in turn before an exploration's plan gives up


@dataclass(frozen=True)
class PlannerParams:
    grid: GridParams = field(default_factory=GridParams)
    max_projection_m: float = 1.0  # farther than this from free space, a start or goal is blocked
    escape_max_m: float = 0.5  # a start in the inflation layer must reach free space within this (escape.py)
    approach_max_m: float = 1.5  # an approach point must lie this close to the object's box
    output_spacing_m: float = 0.05  # of the A* seed path when it is the answer
    v_max_mps: float = RobotDescription().v_max_mps  # the robot description's (ROBOT_V_MAX_MPS)
    a_max_mps2: float = RobotDescription().a_max_mps2
    profile: str = "fast"  # a name in profiles.PROFILES


def _check_inside(grid: InflatedGrid, point: np.ndarray, what: str, reason: str) -> None:
    low, high = grid.origin_world_m, grid.origin_world_m + np.array(grid.shape) * grid.cell_size_m
    if np.any(point < low) or np.any(point >= high):
        spans = ", ".join(f"{axis} {a:.2f} to {b:.2f}" for axis, a, b in zip("xyz", low, high))
        raise PlanFailure(reason, f"the {what} {np.round(point, 2).tolist()} lies outside the map ({spans} m)")


def resolve_goal(
    request: PlanRequest, objects: dict[int, ObjectInstance]
) -> tuple[tuple[float, float, float], tuple[np.ndarray, np.ndarray] | None]:
    """(goal point, the object's box for an `approach` goal, else None) of a query; the object of
    a goal_object_id is looked up in the robot's registry `objects` (PlanFailure unknown_object)."""
    goal_object = request.goal_object
    if request.goal_object_id is not None:
        goal_object = objects.get(request.goal_object_id)
        if goal_object is None:
            raise PlanFailure(
                "unknown_object",
                f"robot {request.robot_id!r} has no object {request.goal_object_id} in its registry "
                f"(known ids: {sorted(objects)[:20]})",
            )
    if goal_object is None:
        return request.goal_world_m, None
    goal_world_m = request.goal_world_m or goal_object.centroid_world_m
    if request.goal_mode != "approach":
        return goal_world_m, None
    return goal_world_m, (np.asarray(goal_object.aabb_min_world_m), np.asarray(goal_object.aabb_max_world_m))


def _way_out(grid: InflatedGrid, start: np.ndarray, toward: np.ndarray, params: PlannerParams, **regions):
    return start_way_out(
        grid,
        start,
        toward,
        robot_radius_m=params.grid.robot_radius_m,
        inflation_m=params.grid.inflation_m,
        escape_max_m=params.escape_max_m,
        **regions,
    )


def _project(grid: InflatedGrid, point: np.ndarray, params: PlannerParams, what: str, reason: str):
    cell = grid.nearest_free(grid.cell_of(point), max_distance_m=params.max_projection_m)
    if cell is None or np.linalg.norm(grid.centres(np.array(cell)) - point) > params.max_projection_m:
        raise PlanFailure(
            reason,
            f"the {what} {np.round(point, 2).tolist()} has no free space within "
            f"{params.max_projection_m} m in the current map",
        )
    return cell


def _joined(grid: InflatedGrid, point: np.ndarray, cell, params: PlannerParams, what: str, reason: str):
    """Whether a start or goal (`what`) and the free cell it was projected to are joined by the
    straight link the path takes between them: the point keeps the robot radius from the map, and
    so does the link. A point in a pocket too narrow for a free cell (3 r) but wide enough for the
    robot (2 r) projects to free space across the pocket's wall: its link crosses the map (issue 37)."""
    r = params.grid.robot_radius_m
    own_m = float(grid.surface_distance.sample(point[None])[0][0])
    where = np.round(point, 2).tolist()
    if not keeps_radius(own_m, r):
        raise PlanFailure(reason, f"the {what} {where} lies {own_m:.2f} m from a mapped surface, closer than the "
                                  f"robot radius {r:.2f} m")  # fmt: skip
    centre = grid.centres(np.array(cell))
    if not keeps_radius(trajectory_clearance_m(grid, np.vstack([centre, point])), r):
        raise PlanFailure(
            "goal_unreachable" if what == "goal" else reason,
            f"the {what} {where} keeps {own_m:.2f} m from the map's surfaces, but the free space nearest it "
            f"({np.round(centre, 2).tolist()}) lies across one: no path keeping the robot radius {r:.2f} m joins them",
        )


def plan_path(
    grid: InflatedGrid,
    start_world_m,
    goal_world_m,
    *,
    params: PlannerParams,
    goal_box_world_m: tuple[np.ndarray, np.ndarray] | None = None,
    deadline_s: float | None = None,
    start_velocity_world_mps=None,
) -> PlannedPath:
    """Plans to goal_world_m, or with goal_box_world_m to the approach point of that box (its
    centre being goal_world_m); from start_velocity_world_mps when the robot moves. Raises
    PlanFailure with a reason code when there is no path."""
    profile = profile_named(params.profile)
    stage_ms: dict[str, float] = {}
    clock = time.perf_counter()
    goal = np.asarray(goal_world_m, float)
    _check_inside(grid, np.asarray(start_world_m, float), "start", "start_outside_map")
    carry, start_speed = carry_on(start_world_m, start_velocity_world_mps, params.a_max_mps2)
    start = carry[-1]
    _check_inside(grid, start, "start (after carrying on for the braking distance)", "start_outside_map")
    escapes = profile.start_escape
    approach = dict(approach_max_m=params.approach_max_m)
    way_out = start[None]  # the polyline flown before the planned path, ending where that starts
    if goal_box_world_m is not None:
        if escapes:
            way_out = _way_out(grid, start, goal, params)
            start_cell = grid.cell_of(way_out[-1])
        else:
            start_cell = _project(grid, start, params, "start", "start_blocked")
        tried: tuple[int, ...] = ()
        while True:
            try:
                goal_cell, goal = approach_cell(grid, start_cell, start, goal_box_world_m, goal, **approach)
                break
            except PlanFailure as failure:
                if not escapes or failure.reason != "goal_unreachable" or len(tried) >= MAX_POCKETS:
                    raise
            # The start's free pocket may be a bubble of its own (escape.py): leave it for another.
            tried += (int(grid.components[start_cell]),)
            way_out = _way_out(grid, start, goal, params, avoid_components=tried)
            start_cell = grid.cell_of(way_out[-1])
    else:
        _check_inside(grid, goal, "goal", "goal_outside_map")
        goal_cell = _project(grid, goal, params, "goal", "goal_blocked")
        _joined(grid, goal, goal_cell, params, "goal", "goal_blocked")
        if escapes:
            way_out = _way_out(grid, start, goal, params, component=grid.components[goal_cell])
            start_cell = grid.cell_of(way_out[-1])
        else:
            start_cell = _project(grid, start, params, "start", "start_blocked")
            _joined(grid, start, start_cell, params, "start", "start_blocked")
        if grid.components[goal_cell] != grid.components[start_cell]:
            raise PlanFailure(
                "goal_unreachable",
                f"the goal {np.round(goal, 2).tolist()} lies in free space that no free path connects to the start "
                "in the current map",
            )
    stage_ms["project"], clock = (time.perf_counter() - clock) * 1000, time.perf_counter()
    if goal_cell == start_cell and start_speed == 0.0 and len(way_out) == 1:
        return _already_there(grid, start, goal, params, stage_ms)
    try:
        skeleton, search = _search(grid, start_cell, goal_cell, profile, deadline_s)
    except SearchTimeout as exc:
        raise PlanFailure("timeout", f"the search ran out of its time budget: {exc}") from None
    if skeleton is None:
        raise PlanFailure(
            "goal_unreachable", "no collision-free path connects the start to the goal in the current map"
        )
    stage_ms["astar"], clock = (time.perf_counter() - clock) * 1000, time.perf_counter()
    if profile.prune_seed:
        skeleton = grid.prune_line_of_sight(skeleton)
        stage_ms["prune"], clock = (time.perf_counter() - clock) * 1000, time.perf_counter()
    job = PathJob(
        grid,
        np.vstack([carry[:-1], way_out]),
        skeleton,
        goal,
        robot_radius_m=params.grid.robot_radius_m,
        inflation_m=params.grid.inflation_m,
        output_spacing_m=params.output_spacing_m,
        v_max_mps=params.v_max_mps,
        a_max_mps2=params.a_max_mps2,
        deadline_s=deadline_s,
        stage_ms=stage_ms,
    )
    path = profile.path(job)
    path.times_s = time_optimal_times_s(
        path.points_world_m,
        v_max_mps=params.v_max_mps,
        a_max_mps2=params.a_max_mps2,
        start_speed_mps=start_speed,
        speed_limits_mps=near_surface_speeds_mps(grid, path.points_world_m, params),
    )
    path.goal_world_m, path.stage_ms = goal, stage_ms
    path.search = SEARCHES[search].format(factor=profile.corridor_factor)
    clock = time.perf_counter()
    if np.isnan(path.min_clearance_m):  # the spline path checked itself; the A* path not yet
        path.min_clearance_m = trajectory_clearance_m(grid, path.points_world_m)
    path.verified = keeps_radius(path.min_clearance_m, params.grid.robot_radius_m)
    stage_ms["check"] = (time.perf_counter() - clock) * 1000
    return path


STILL_S = 0.1  # an "already there" trajectory's duration when its ends coincide


def _already_there(grid: InflatedGrid, start: np.ndarray, goal: np.ndarray, params: PlannerParams, stage_ms):
    """The trajectory of a robot at rest in the goal's own cell (an approach point is the start's
    cell when the robot is already near the object): straight to the goal, or a stay of STILL_S
    when it stands on it; a trajectory's times must increase."""
    if np.linalg.norm(goal - start) > 1e-9:
        points = np.array([start, goal])
        times = time_optimal_times_s(points, v_max_mps=params.v_max_mps, a_max_mps2=params.a_max_mps2)
    else:
        points, times = np.array([start, start]), np.array([0.0, STILL_S])
    path = PlannedPath(points, times, goal, params.profile, stage_ms=stage_ms, search="none: already there")
    path.min_clearance_m = trajectory_clearance_m(grid, points)
    path.verified = keeps_radius(path.min_clearance_m, params.grid.robot_radius_m)
    return path


def near_surface_speeds_mps(grid: InflatedGrid, points_world_m: np.ndarray, params: PlannerParams) -> np.ndarray:
    """(N,) the speed cap at each point: v_max from SLOW_WITHIN_R radii off the map's surfaces
    on, down linearly to SLOW_MPS at the robot radius (and below it)."""
    r = params.grid.robot_radius_m
    clearance = grid.surface_distance.sample(points_world_m)[0]
    share = np.clip((clearance - r) / ((SLOW_WITHIN_R - 1.0) * r), 0.0, 1.0)
    return SLOW_MPS + share * (params.v_max_mps - SLOW_MPS)


def carry_on(start_world_m, velocity_world_mps, a_max_mps2: float) -> tuple[np.ndarray, float]:
    """(the straight polyline (K, 3) a robot moving at velocity flies from start while it can
    still brake, its speed): the start alone, and 0, for a robot at rest."""
    start = np.asarray(start_world_m, float)
    velocity = np.zeros(3) if velocity_world_mps is None else np.asarray(velocity_world_mps, float)
    speed = float(np.linalg.norm(velocity))
    if speed < MOVING_MPS:
        return start[None], 0.0
    length_m = CARRY_MARGIN * speed**2 / (2 * a_max_mps2)
    steps = max(2, int(np.ceil(length_m / CARRY_SPACING_M)) + 1)
    return start + np.outer(np.linspace(0.0, length_m, steps), velocity / speed), speed


def plan_exploration(
    grid: InflatedGrid,
    start_world_m,
    *,
    params: PlannerParams,
    z_band_world_m: tuple[float, float],
    visited_world_m: np.ndarray,
    deadline_s: float | None = None,
    start_velocity_world_mps=None,
) -> tuple[PlannedPath, list[Frontier]]:
    """(the path to the first frontier's viewpoint that plans, the frontiers from it on); PlanFailure
    no_frontier when none is left, or none of the first MAX_FRONTIER_TRIES plans; start_blocked
    when each of those failed so (the start is the matter, not the frontiers)."""
    carry, _ = carry_on(start_world_m, start_velocity_world_mps, params.a_max_mps2)
    _check_inside(grid, carry[-1], "start", "start_outside_map")
    start_cell = grid.nearest_free(grid.cell_of(carry[-1]), max_distance_m=params.escape_max_m)
    known_m3 = explored_m3(grid.states, grid.cell_size_m)
    frontiers = [] if start_cell is None else find_frontiers(
        grid, grid.states, start_cell, z_band_world_m=z_band_world_m, visited_world_m=visited_world_m
    )  # fmt: skip
    failures, start_blocked = [], []
    for index, frontier in enumerate(frontiers[:MAX_FRONTIER_TRIES]):
        try:
            path = plan_path(
                grid,
                start_world_m,
                frontier.viewpoint_world_m,
                params=params,
                deadline_s=deadline_s,
                start_velocity_world_mps=start_velocity_world_mps,
            )
        except PlanFailure as failure:
            failures.append(f"{np.round(frontier.viewpoint_world_m, 2).tolist()}: {failure.reason}")
            start_blocked += [failure] if failure.reason == "start_blocked" else []
            continue
        return path, frontiers[index:]
    if failures and len(start_blocked) == len(failures):
        raise start_blocked[0]
    tried = f"; planning to the nearest failed ({', '.join(failures)})" if failures else ""
    raise PlanFailure(
        "no_frontier",
        f"no frontier the robot can reach is left between z {z_band_world_m[0]:.2f} and {z_band_world_m[1]:.2f} m "
        f"(the map knows {known_m3:.1f} m^3){tried}",
    )


def _search(grid: InflatedGrid, start_cell, goal_cell, profile: PlannerProfile, deadline_s):
    """(the A* path's cell centres (K, 3) or None, how it was found: SEARCHES' key). With the
    profile's corridor factor: once the coarse grid's landmarks are all made (the planner makes
    them while idle, grid.prepare), A* over the whole grid at full resolution guided by them;
    until then inside a corridor around a coarse path first. Over the whole grid, guided by
    whatever landmarks there are, when there is no corridor, or none holds a path."""
    weight, factor = profile.astar_heuristic_weight, profile.corridor_factor
    landmarks = dict(landmarks=grid.coarse_landmarks(factor), landmark_factor=factor) if factor else {}
    if factor and grid.coarse_landmarks_complete(factor):
        cells = astar(
            grid.blocked, start_cell, goal_cell, deadline_s=deadline_s,
            heuristic_weight=max(weight, GUIDED_HEURISTIC_WEIGHT), **landmarks,
        )  # fmt: skip
        return (None if cells is None else grid.centres(cells)), "guided"
    if factor:
        path = _corridor_search(grid, start_cell, goal_cell, factor, weight, deadline_s)
        if path is not None:
            return path, "corridor"
    cells = astar(grid.blocked, start_cell, goal_cell, deadline_s=deadline_s, heuristic_weight=weight, **landmarks)
    return (None if cells is None else grid.centres(cells)), "full"


SEARCHES = {
    "guided": "A* at full resolution over the whole grid, guided by landmarks on the grid {factor}x coarser",
    "corridor": "A* at full resolution in a corridor around a path on the grid {factor}x coarser",
    "full": "A* at full resolution over the whole grid",
}
# Guided by the coarse landmarks, over a floor's whole grid: on 30 x 20 and 40 x 30 m floors
# (18 M and 36 M cells, 20 pairs 20 m apart or more) p95 7.7 and 11.5 ms at 2, 43 and 105 ms at 1.2,
# where a corridor search took up to 200 ms (a coarse path through cells whose free parts do not
# join holds no path: wider corridors, then the whole grid unguided, 3.1 s).
GUIDED_HEURISTIC_WEIGHT = 2.0
CORRIDOR_WIDTHS = (1, 2, 4)  # coarse cells on each side of the coarse path, wider while one holds no path
COARSE_HEURISTIC_WEIGHT = 1.0  # the profile's: at 2, with landmarks, more coarse paths ran through unjoined cells
CORRIDOR_HEURISTIC_WEIGHT = 2.0  # inside the corridor the path has little room to be longer


def _corridor_search(grid: InflatedGrid, start_cell, goal_cell, factor: int, weight: float, deadline_s):
    """A* at full resolution confined to the coarse cells near a path on the passable coarse grid
    (grid.coarse_passable: any free cell, so doorways stay open), both guided by the landmarks
    made so far; None when no corridor of CORRIDOR_WIDTHS holds a path (a coarse path through
    cells whose free parts do not join)."""
    passable, landmarks = grid.coarse_passable(factor), grid.coarse_landmarks(factor)
    coarse = astar(
        ~passable,
        tuple(c // factor for c in start_cell),
        tuple(c // factor for c in goal_cell),
        deadline_s=deadline_s,
        heuristic_weight=max(weight, COARSE_HEURISTIC_WEIGHT),
        landmarks=landmarks,
    )
    if coarse is None:
        return None
    for width in CORRIDOR_WIDTHS:
        corridor = np.zeros(passable.shape, bool)
        for offset in np.ndindex(*(2 * width + 1,) * 3):
            cells = np.clip(coarse + np.asarray(offset) - width, 0, np.asarray(passable.shape) - 1)
            corridor[cells[:, 0], cells[:, 1], cells[:, 2]] = True
        cells = astar(
            grid.blocked,
            start_cell,
            goal_cell,
            deadline_s=deadline_s,
            heuristic_weight=max(weight, CORRIDOR_HEURISTIC_WEIGHT),
            corridor=corridor,
            corridor_factor=factor,
            landmarks=landmarks,
            landmark_factor=factor,
        )
        if cells is not None:
            return grid.centres(cells)
    return None


def warm_up(profiles=tuple(PROFILES)) -> None:
    """Compiles (or loads from numba's cache) the search, the approach point's, the cost, the
    pruning and exploration's distances, and initialises torch for the paper profile, so that no
    query pays for it: a plan around a pillar in a 1.5 m box, and one to it."""
    states = np.full((30, 30, 20), MapSlices.FREE, np.uint8)
    states[12:18, 12:18, :] = MapSlices.OCCUPIED
    states[[0, -1], :, :] = states[:, [0, -1], :] = states[:, :, [0, -1]] = MapSlices.OCCUPIED
    grid = InflatedGrid.from_states(states, np.zeros(3), 0.05, GridParams())
    for profile in profiles:
        plan_path(grid, [0.35, 0.75, 0.5], [1.15, 0.75, 0.5], params=PlannerParams(profile=profile))
    pillar = (np.array([0.6, 0.6, 0.05]), np.array([0.9, 0.9, 0.95]))
    plan_path(grid, [0.35, 0.75, 0.5], [0.75, 0.75, 0.5], params=PlannerParams(), goal_box_world_m=pillar)
    geodesic_distance_m(grid.blocked, grid.cell_of([0.35, 0.75, 0.5]), grid.cell_size_m)  # exploration's
