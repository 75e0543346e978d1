import numpy as np
import pytest

from liftnav.messages import MapSlices
from liftnav.polyline import path_length_m, resample, trim_ends
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlanFailure, PlannerParams, plan_path
from tests.conftest import box_room_states, object_instance

CELL = 0.05


def room_grid(**kwargs) -> InflatedGrid:
    return InflatedGrid.from_states(box_room_states(**kwargs), np.zeros(3), CELL, GridParams())


def distance_to_occupied_m(states, points):
    """Exact distance of points to the union of occupied cells (axis-aligned cubes)."""
    cells = np.argwhere(states == MapSlices.OCCUPIED)
    lo, hi = cells * CELL, (cells + 1) * CELL
    gap = np.maximum(np.maximum(lo[None] - points[:, None], points[:, None] - hi[None]), 0)
    return np.linalg.norm(gap, axis=2).min(axis=1)


def test_free_cells_keep_the_inflation_radius_from_every_obstacle():
    states = box_room_states()
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    free_centres = grid.centres(np.argwhere(~grid.blocked))
    sample = free_centres[np.random.default_rng(0).choice(len(free_centres), 500, replace=False)]
    assert distance_to_occupied_m(states, sample).min() >= GridParams().inflation_m


def test_path_around_a_pillar_keeps_the_robot_radius_and_ends_exactly():
    states = box_room_states()
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    start, goal = np.array([0.5, 1.25, 0.75]), np.array([2.5, 1.25, 0.75])  # pillar in between
    path = plan_path(grid, start, goal, params=PlannerParams())
    np.testing.assert_allclose(path.points_world_m[0], start)
    np.testing.assert_allclose(path.points_world_m[-1], goal)
    dense = resample(path.points_world_m, 0.01)
    assert distance_to_occupied_m(states, dense).min() >= GridParams().robot_radius_m
    assert path_length_m(path.points_world_m) > 2.0  # it went around
    assert np.all(np.diff(path.times_s) > 0)


def test_object_goal_stops_at_an_approach_point_in_front_of_the_object():
    states = box_room_states()
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    pillar = (np.array([1.25, 1.0, 0.0]), np.array([1.75, 1.5, 1.5]))
    path = plan_path(
        grid, [0.5, 1.25, 0.75], pillar[0] / 2 + pillar[1] / 2, params=PlannerParams(), goal_box_world_m=pillar
    )
    end = path.points_world_m[-1]
    assert end[0] < pillar[0][0]  # on the start's side of the pillar, facing it
    assert abs(end[1] - 1.25) <= CELL and abs(end[2] - 0.75) <= 2 * CELL
    assert distance_to_occupied_m(states, resample(path.points_world_m, 0.01)).min() >= GridParams().robot_radius_m


def test_a_table_is_approached_from_beside_or_above_never_from_beneath_its_top():
    states = box_room_states(pillar=False)
    states[25:35, 20:30, 10:12] = MapSlices.OCCUPIED  # a table top, x 1.25-1.75, y 1.0-1.5, z 0.5-0.6 m
    for leg_x, leg_y in ((25, 20), (34, 20), (25, 29), (34, 29)):
        states[leg_x, leg_y, :10] = MapSlices.OCCUPIED
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    top = (np.array([1.25, 1.0, 0.5]), np.array([1.75, 1.5, 0.6]))  # what the lifter holds: the top
    path = plan_path(grid, [0.5, 1.25, 0.3], top[0] / 2 + top[1] / 2, params=PlannerParams(), goal_box_world_m=top)
    end = path.points_world_m[-1]
    under = np.all((end[:2] >= top[0][:2]) & (end[:2] <= top[1][:2])) and end[2] < top[0][2]
    assert not under, end
    assert distance_to_occupied_m(states, resample(path.points_world_m, 0.01)).min() >= GridParams().robot_radius_m


def test_a_table_is_approached_on_the_robots_side_though_its_lifted_box_is_nearer_another():
    """The lifted box falls short of the mapped top at the robot's end (bench mission's kitchen):
    the nearest free cells are at the far end, but a cell within one standoff of them is at the
    robot's, 0.3 m away: the approach point is the one the shortest path reaches."""
    states = box_room_states(pillar=False)
    states[20:40, 20:30, 14:16] = MapSlices.OCCUPIED  # a table top, x 1.0-2.0, y 1.0-1.5, z 0.7-0.8 m
    for leg_x, leg_y in ((20, 20), (39, 20), (20, 29), (39, 29)):
        states[leg_x, leg_y, :14] = MapSlices.OCCUPIED
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    lifted = (np.array([1.0, 1.0, 0.7]), np.array([1.9, 1.5, 0.8]))  # 0.1 m short of the top's east end
    start = [2.3, 1.25, 0.75]
    path = plan_path(grid, start, lifted[0] / 2 + lifted[1] / 2, params=PlannerParams(), goal_box_world_m=lifted)
    end = path.points_world_m[-1]
    assert end[0] > 2.0, end  # the east end, the robot's: not round the table to the west end
    assert path_length_m(path.points_world_m) < 0.5
    assert distance_to_occupied_m(states, resample(path.points_world_m, 0.01)).min() >= GridParams().robot_radius_m


def test_a_tv_is_approached_from_its_own_side_of_the_wall():
    """Free cells behind the wall a tv hangs on lie within one standoff of the nearest in front of
    it: only those with a line of sight to the tv's box count, so a robot in the next room goes
    round through the door to the front."""
    states = box_room_states(pillar=False)
    states[30:32, :40, :] = MapSlices.OCCUPIED  # a wall at x 1.5-1.6 m; a doorway at y 2.0-2.5
    states[29, 16:28, 12:20] = MapSlices.OCCUPIED  # the tv on its west face
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    tv = (np.array([1.45, 0.8, 0.6]), np.array([1.5, 1.4, 1.0]))
    path = plan_path(grid, [2.2, 1.1, 0.8], tv[0] / 2 + tv[1] / 2, params=PlannerParams(), goal_box_world_m=tv)
    end = path.points_world_m[-1]
    assert end[0] < 1.45 and 0.8 <= end[1] <= 1.4, end  # in front of it
    assert np.max(path.points_world_m[:, 1]) > 2.0  # through the doorway


def test_failures_carry_reason_codes():
    grid = room_grid()
    with pytest.raises(PlanFailure) as outside:
        plan_path(grid, [10.0, 10.0, 10.0], [1.0, 1.0, 0.75], params=PlannerParams())
    assert outside.value.reason == "start_outside_map" and "outside the map" in outside.value.message
    with pytest.raises(PlanFailure) as goal_outside:
        plan_path(grid, [0.5, 0.5, 0.75], [1.0, -1.0, 0.75], params=PlannerParams())
    assert goal_outside.value.reason == "goal_outside_map"
    for profile in ("fast", "astar-seed"):  # within r of the pillar: the robot cannot stand there
        with pytest.raises(PlanFailure) as blocked:
            plan_path(grid, [1.2, 1.25, 0.75], [0.5, 0.5, 0.75], params=PlannerParams(profile=profile))
        assert blocked.value.reason == "start_blocked" and "closer than the robot radius" in blocked.value.message
    with pytest.raises(PlanFailure) as goal:
        plan_path(grid, [0.5, 0.5, 0.75], [1.5, 1.25, 0.75], params=PlannerParams(max_projection_m=0.1))
    assert goal.value.reason == "goal_blocked"  # inside the pillar
    states = box_room_states(pillar=False)
    states[30, :, :] = MapSlices.OCCUPIED  # a wall splits the room
    split = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    with pytest.raises(PlanFailure) as unreachable:
        plan_path(split, [0.5, 1.25, 0.75], [2.5, 1.25, 0.75], params=PlannerParams())
    assert unreachable.value.reason == "goal_unreachable"


def test_unknown_space_is_an_obstacle_unless_configured_free():
    states = box_room_states(pillar=False)
    states[20:40, :, :] = MapSlices.UNKNOWN
    assert InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams()).blocked[30, 25, 15]
    assert not InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams(), unknown_is_occupied=False).blocked[
        30, 25, 15
    ]


def test_trim_ends_cuts_the_requested_length():
    line = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    trimmed = trim_ends(line, 0.15)
    np.testing.assert_allclose(trimmed[[0, -1], 0], [0.15, 0.85])
    np.testing.assert_allclose(trim_ends(line, 0.6), [[0.5, 0, 0]])


@pytest.mark.parametrize("profile", ["fast", "paper"])
def test_spline_profiles_plan_around_the_pillar_and_say_so(profile):
    states = box_room_states()
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    start, goal = np.array([0.5, 1.25, 0.75]), np.array([2.5, 1.25, 0.75])
    path = plan_path(grid, start, goal, params=PlannerParams(profile=profile))
    assert path.planner == profile
    np.testing.assert_allclose(path.points_world_m[[0, -1]], [start, goal])
    assert distance_to_occupied_m(states, resample(path.points_world_m, 0.01)).min() >= GridParams().robot_radius_m


def test_spline_timing_respects_the_limits_and_starts_and_ends_at_rest():
    grid = room_grid()
    start, goal = np.array([0.5, 1.25, 0.75]), np.array([2.5, 1.25, 0.75])
    v_max, a_max = 0.8, 0.5
    path = plan_path(grid, start, goal, params=PlannerParams(profile="fast", v_max_mps=v_max, a_max_mps2=a_max))
    points, times = path.points_world_m, path.times_s
    dt = np.diff(times)
    assert np.all(dt > 0)
    steps = np.diff(points, axis=0)
    ds = np.linalg.norm(steps, axis=1)
    assert np.all(ds / dt <= v_max * 1.01)
    for end in (0, -1):  # from rest and to rest under a <= a_max: mean speed <= sqrt(2 a ds) / 2
        assert ds[end] / dt[end] <= np.sqrt(2 * a_max * ds[end]) / 2 * 1.01
    # Along the spline (junctions with the links excluded) the acceleration stays within a_max.
    first = int(np.flatnonzero(np.all(points == path.spline_world_m[0], axis=1))[0])
    last = first + len(path.spline_world_m) - 1
    velocity = steps / dt[:, None]
    acceleration = np.linalg.norm(np.diff(velocity, axis=0), axis=1) / ((dt[:-1] + dt[1:]) / 2)
    assert acceleration[first + 1 : last - 2].max() <= a_max * 1.05
    assert path.jerk_mps3().max() > 0 and path.jerk_mps3(2 * path.spline_duration_s).max() < path.jerk_mps3().max()
    with pytest.raises(ValueError):
        path.jerk_mps3(0.5 * path.spline_duration_s)  # faster than the limits allow


def test_plan_requests_need_exactly_one_kind_of_object_goal():
    from liftnav.messages import PlanRequest

    common = dict(robot_id="r", request_id="q", start_world_m=(0, 0, 0))
    assert PlanRequest(**common, goal_object_id=3).goal_world_m is None
    with pytest.raises(ValueError, match="needs a goal"):
        PlanRequest(**common)
    with pytest.raises(ValueError, match="not both"):
        PlanRequest(**common, goal_object_id=3, goal_object=object_instance())


def test_nearest_free_cell_is_searched_within_the_projection_radius():
    grid = room_grid()
    inside_pillar = grid.cell_of([1.5, 1.25, 0.75])
    near = grid.nearest_free(inside_pillar, max_distance_m=1.0)
    assert near is not None and not grid.blocked[near]
    assert grid.nearest_free(inside_pillar, max_distance_m=0.1) is None


def l_corridor_states() -> np.ndarray:
    """A 35 cm wide corridor with one right-angle corner: its free band is one cell wide."""
    states = np.full((60, 60, 30), MapSlices.OCCUPIED, np.uint8)
    states[6:54, 6:13, 6:24] = MapSlices.FREE
    states[47:54, 6:54, 6:24] = MapSlices.FREE
    return states


def l_corridor_grid() -> InflatedGrid:
    return InflatedGrid.from_states(l_corridor_states(), np.zeros(3), CELL, GridParams())


def test_a_fast_spline_that_cuts_the_corner_falls_back_to_the_astar_path(monkeypatch):
    from dataclasses import replace

    from services.planner.profiles import PROFILES
    from services.planner.spline_optimizer import FAST

    grid, start, goal = l_corridor_grid(), [0.5, 0.475, 0.75], [2.525, 2.5, 0.75]
    own = plan_path(grid, start, goal, params=PlannerParams(profile="fast"))
    assert own.planner == "fast" and own.fallback_reason is None and own.verified
    # Nine control points along the L, never optimised: the spline cuts the corner through the wall.
    monkeypatch.setitem(PROFILES, "fast", replace(FAST, iterations=0, control_spacing_m=3.0, min_control_points=9))
    path = plan_path(grid, start, goal, params=PlannerParams(profile="fast"))
    assert path.planner == "astar-seed" and path.spline_world_m is None
    assert path.fallback_reason == "the fast spline came closer than the robot radius to a mapped surface"
    assert path.verified and path.min_clearance_m >= GridParams().robot_radius_m
    np.testing.assert_allclose(path.points_world_m[[0, -1]], [start, goal])


def test_every_profile_the_settings_accept_is_registered():
    from typing import get_args

    from services.planner.profiles import PROFILES
    from services.planner.settings import PlannerSettings

    assert set(get_args(PlannerSettings.model_fields["profile"].annotation)) == set(PROFILES)
    known = "fast, fast-sums, paper, astar-seed"
    with pytest.raises(ValueError, match=f"unknown planner profile 'nope'; profiles: {known}"):
        plan_path(room_grid(), [0.5, 1.25, 0.75], [2.5, 1.25, 0.75], params=PlannerParams(profile="nope"))


def test_a_doorway_narrower_than_two_coarse_cells_stays_open_in_the_hierarchy_and_the_path_takes_it():
    """Two rooms joined by a doorway whose free part (after inflation) is 4 cells wide, placed so
    that no 4 x 4 x 4 block of cells lies wholly in it: the conservative coarse grid (blocked when
    any cell is) closes it, the passable one (open when any cell is free) keeps it, and the fast
    profile plans through it, its seed found in the corridor (the reply says so)."""
    states = box_room_states((80, 40, 24), pillar=False)
    states[40:42, :, :] = MapSlices.OCCUPIED  # the wall between the rooms
    states[40:42, 19:29, 1:-1] = MapSlices.FREE  # a doorway 0.5 m wide, floor to ceiling: free y 22-25 after inflation
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    door = ~grid.blocked[40:42, :, 12]
    assert 1 <= door.any(axis=0).sum() <= 7  # what inflation leaves of the doorway
    blocks = grid.blocked[:80, :40, :24].reshape(20, 4, 10, 4, 6, 4)
    assert blocks.any(axis=(1, 3, 5))[10, :, 3].all()  # a coarse grid blocked where any cell is closes it
    assert grid.coarse_passable(4)[10, :, 3].any()
    start, goal = np.array([1.0, 1.0, 0.6]), np.array([3.0, 1.0, 0.6])
    path = plan_path(grid, start, goal, params=PlannerParams(profile="fast"))
    assert path.search.startswith("A* at full resolution in a corridor")
    crossing = path.points_world_m[np.argmin(np.abs(path.points_world_m[:, 0] - 2.05))]
    assert 0.95 <= crossing[1] <= 1.45  # through the doorway
    dense = resample(path.points_world_m, 0.01)
    assert distance_to_occupied_m(states, dense).min() >= GridParams().robot_radius_m


def test_resampling_keeps_the_ends_and_every_corner_and_steps_no_longer_than_asked_nor_zero():
    corners = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [1.0, 0.33, 0], [0.2, 0.9, 0.5]])
    points = resample(corners, 0.1)
    np.testing.assert_allclose(points[[0, -1]], corners[[0, -1]])
    for corner in corners:
        assert np.min(np.linalg.norm(points - corner, axis=1)) < 1e-12
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert steps.max() <= 0.1 + 1e-12 and steps.min() > 0  # the repeated corner is one point: times must increase
    assert path_length_m(points) == pytest.approx(path_length_m(corners))
    assert len(points) == 1 + 10 + 4 + int(np.ceil(np.linalg.norm(corners[4] - corners[3]) / 0.1))


def test_a_robot_already_at_the_approach_point_gets_a_trajectory_whose_times_increase():
    """Near the object the approach point is the start's own cell (a replan when the target moved a
    little): the trajectory goes straight to it, or stays, never has two points at one time."""
    grid = InflatedGrid.from_states(box_room_states(), np.zeros(3), CELL, GridParams())
    pillar = (np.array([1.25, 1.0, 0.0]), np.array([1.75, 1.5, 1.5]))
    first = plan_path(grid, [0.5, 1.25, 0.75], [1.5, 1.25, 0.75], params=PlannerParams(), goal_box_world_m=pillar)
    end = first.points_world_m[-1]
    for start in (end, end + [0.01, 0.0, 0.0], end + [-0.03, 0.02, 0.0]):
        path = plan_path(grid, start, [1.5, 1.25, 0.75], params=PlannerParams(), goal_box_world_m=pillar)
        assert len(path.points_world_m) >= 2 and np.all(np.diff(path.times_s) > 0) and path.verified
        assert np.linalg.norm(path.points_world_m[-1] - end) <= CELL


def pocket_grid() -> InflatedGrid:
    """A room with a thin wall at x 2.00-2.05 m; behind it a closed pocket 0.25 m deep to the outer
    wall: the robot (2 r = 0.2 m) fits in it, a free cell (3 r) does not."""
    states = box_room_states(shape=(47, 50, 30), pillar=False)
    states[40, :, :] = MapSlices.OCCUPIED
    return InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())


@pytest.mark.parametrize("profile", ["fast", "paper", "astar-seed"])
def test_a_goal_whose_nearest_free_space_lies_across_a_wall_is_unreachable_not_planned_through_it(profile):
    # Before: the goal projected to the free cell across the thin wall, and every profile's path,
    # the A* seed's too, ended with a straight link through it (-0.043 m from the map).
    with pytest.raises(PlanFailure) as failure:
        plan_path(pocket_grid(), [0.5, 1.25, 0.75], [2.175, 1.25, 0.75], params=PlannerParams(profile=profile))
    assert failure.value.reason == "goal_unreachable"
    assert "lies across one: no path keeping the robot radius 0.10 m joins them" in str(failure.value)


def test_a_goal_under_the_ceiling_closer_than_the_robot_radius_is_blocked_with_its_distance():
    with pytest.raises(PlanFailure) as failure:
        plan_path(room_grid(pillar=False), [0.5, 1.25, 0.75], [2.5, 1.25, 1.40], params=PlannerParams())
    assert failure.value.reason == "goal_blocked"
    # The ceiling's cells are z 1.45-1.50 m; a goal at 1.40 m keeps 0.05 m (the map's distance field
    # reads 0.03 m). Before: a path to it, refused only by the final check (unsafe_trajectory).
    with pytest.raises(PlanFailure, match=r"lies 0\.0\d m from a mapped surface, closer than the robot radius 0\.10 m"):
        plan_path(room_grid(pillar=False), [0.5, 1.25, 0.75], [2.5, 1.25, 1.40], params=PlannerParams())
    assert plan_path(room_grid(pillar=False), [0.5, 1.25, 0.75], [2.5, 1.25, 1.30], params=PlannerParams()).verified
