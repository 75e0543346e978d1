"""Exploration's frontiers (services/planner/frontiers.py) on planning grids with unknown space."""

import numpy as np
import pytest

from liftnav.messages import MapSlices
from services.planner.failures import PlanFailure
from services.planner.frontiers import explored_m3, find_frontiers, frontier_cells
from services.planner.geodesic import geodesic_distance_m
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlannerParams, plan_exploration
from tests.conftest import box_room_states

CELL = 0.05
BAND = (0.25, 1.25)


def _grid(states) -> InflatedGrid:
    return InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())


def two_unknown_rooms() -> np.ndarray:
    """A 3 x 2.5 m room known up to x = 2 m, with unknown space beyond and a pocket of unknown at
    the far y end reached only round a wall."""
    states = box_room_states(pillar=False)
    states[40:, :, :] = MapSlices.UNKNOWN  # x >= 2 m
    states[5:25, 30:32, :] = MapSlices.OCCUPIED  # a wall at y = 1.5 m from x 0.25 to 1.25 m
    states[8:22, 42:49, :] = MapSlices.UNKNOWN  # behind it, y >= 2.1 m
    return states


def test_frontier_cells_are_free_cells_beside_unknown_space_within_the_band():
    states = two_unknown_rooms()
    cells = frontier_cells(states, (5, 25))
    assert cells[39, 10, 15] and not cells[38, 10, 15]  # the last free column before the unknown
    assert not cells[39, 10, 2] and not cells[39, 10, 27]  # below and above the band
    assert not np.any(cells & (states != MapSlices.FREE))


def test_the_nearest_frontier_by_path_comes_first_and_its_viewpoint_is_reachable_and_near_it():
    states = two_unknown_rooms()
    grid = _grid(states)
    start = grid.cell_of([0.5, 1.0, 0.75])
    frontiers = find_frontiers(grid, states, start, z_band_world_m=BAND, visited_world_m=np.zeros((0, 3)))
    assert len(frontiers) == 2
    near, far = frontiers
    assert near.centroid_world_m[0] == pytest.approx(1.975, abs=0.01) and far.centroid_world_m[1] > 1.9
    assert near.path_m < far.path_m
    for frontier in frontiers:
        assert not grid.blocked[grid.cell_of(frontier.viewpoint_world_m)]
        assert np.isfinite(geodesic_distance_m(grid.blocked, start, CELL)[grid.cell_of(frontier.viewpoint_world_m)])
    # from the first viewpoint, visited: no viewpoint near it again
    again = find_frontiers(grid, states, start, z_band_world_m=BAND, visited_world_m=near.viewpoint_world_m[None])
    assert all(np.linalg.norm(f.viewpoint_world_m - near.viewpoint_world_m) > 0.5 for f in again)


def test_a_known_room_has_no_frontier_and_its_volume_is_what_it_knows():
    states = box_room_states()
    grid = _grid(states)
    start = grid.cell_of([0.5, 1.0, 0.75])
    assert find_frontiers(grid, states, start, z_band_world_m=BAND, visited_world_m=np.zeros((0, 3))) == []
    assert explored_m3(states, CELL) == pytest.approx(60 * 50 * 30 * CELL**3)


def test_geodesic_distance_goes_round_walls():
    states = box_room_states(pillar=False)
    states[30:32, :45, :] = MapSlices.OCCUPIED  # a wall at x = 1.5 m with a gap at the far y end
    grid = _grid(states)
    distance = geodesic_distance_m(grid.blocked, grid.cell_of([1.0, 0.5, 0.75]), CELL)
    across = distance[grid.cell_of([2.0, 0.5, 0.75])]
    assert across > 2 * (2.25 - 0.5)  # round the wall's end at y = 2.25 m and back
    assert np.isinf(distance[0, 0, 0])  # a wall cell


def test_exploring_from_a_start_within_the_robot_radius_of_a_surface_answers_start_blocked():
    """Every frontier's plan fails at the start, not at the frontier: the answer is the start's
    (the navigator holds a robot so until a newer map clears it), not `no_frontier`."""
    states = two_unknown_rooms()
    states[11:14, 19:22, 14:17] = MapSlices.OCCUPIED  # x 0.55-0.70 m: 5 cm off the start
    with pytest.raises(PlanFailure) as blocked:
        plan_exploration(_grid(states), [0.5, 1.0, 0.75], params=PlannerParams(), z_band_world_m=BAND,
                         visited_world_m=np.zeros((0, 3)))  # fmt: skip
    assert blocked.value.reason == "start_blocked" and "closer than the robot radius" in str(blocked.value)
    path, frontiers = plan_exploration(_grid(two_unknown_rooms()), [0.5, 1.0, 0.75], params=PlannerParams(),
                                       z_band_world_m=BAND, visited_world_m=np.zeros((0, 3)))  # fmt: skip
    assert len(frontiers) == 2 and len(path.points_world_m) > 1
