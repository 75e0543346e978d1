"""A robot that starts where the camera never looked: the mapper clears its body volume
(body_space.py), and the planner leaves the inflation layer around it without giving up the
spline (escape.py). The map is the camera's: an unknown disc around the orbit's centre, as the
sim's outward-looking orbits leave it, the body sphere cleared at the pose on its rim."""

import numpy as np
import pytest

from liftnav.messages import MapSlices
from liftnav.polyline import path_length_m
from liftnav_tools.evaluation import rest_to_rest_bound_s
from services.mapper.body_space import BodyParams, BodyTrail, capsule_cells
from services.mapper.occupancy import PlanningGrid
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlanFailure, PlannerParams, plan_path

CELL = 0.05
RADIUS = GridParams().robot_radius_m


def room_with_unseen_disc(centre_xy=(1.0, 1.5), radius_m=0.6) -> np.ndarray:
    states = np.full((80, 60, 30), MapSlices.FREE, np.uint8)
    states[[0, -1], :, :] = states[:, [0, -1], :] = states[:, :, [0, -1]] = MapSlices.OCCUPIED
    centres = (np.indices(states.shape).transpose(1, 2, 3, 0) + 0.5) * CELL
    states[np.hypot(centres[..., 0] - centre_xy[0], centres[..., 1] - centre_xy[1]) < radius_m] = MapSlices.UNKNOWN
    return states


def clear_body(states: np.ndarray, world_from_cameras: list[np.ndarray]) -> np.ndarray:
    """Runs the mapper's planning grid over the poses: the body volume marked, the states refreshed."""
    grid = PlanningGrid(
        bounds_min_m=(0, 0, 0), bounds_max_m=np.array(states.shape) * CELL, cell_size_m=CELL, tsdf_voxel_m=0.01,
        block_resolution=10,
    )  # fmt: skip
    known = states != MapSlices.UNKNOWN
    grid.carved_free[:] = known & (states == MapSlices.FREE)
    grid.tsdf_occupied[:] = states == MapSlices.OCCUPIED
    trail = BodyTrail(BodyParams())
    for pose in world_from_cameras:
        grid.mark_cells_free(trail.swept_cells(pose, origin_m=grid.origin_m, shape=grid.shape, cell_size_m=CELL))
    grid._touch(np.array([[0, 0, 0], np.array(states.shape) - 1]))
    grid.refresh_states()
    return grid.states


def camera_at(position) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = position
    return pose


@pytest.mark.parametrize("start", [(1.6, 1.5, 0.75), (1.613, 1.488, 0.771)])
def test_a_start_beside_the_unseen_camera_disc_gets_the_spline(start):
    start, goal = np.array(start), np.array([3.5, 1.0, 0.75])
    unseen = room_with_unseen_disc()
    blocked = InflatedGrid.from_states(unseen, np.zeros(3), CELL, GridParams())
    with pytest.raises(PlanFailure) as failure:  # without the body clearing the robot stands in unknown space
        plan_path(blocked, start, goal, params=PlannerParams(profile="fast"))
    assert failure.value.reason == "start_blocked"

    states = clear_body(unseen, [camera_at(start)])
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    assert grid.blocked[grid.cell_of(start)]  # inside the inflation layer ...
    assert grid.surface_distance.sample(start[None])[0][0] >= RADIUS  # ... but the robot fits
    path = plan_path(grid, start, goal, params=PlannerParams(profile="fast"))
    assert path.planner == "fast" and path.verified and path.min_clearance_m >= RADIUS
    np.testing.assert_allclose(path.points_world_m[[0, -1]], [start, goal])
    straight_m = float(np.linalg.norm(goal - start))
    assert path_length_m(path.points_world_m) <= 1.2 * straight_m
    assert path.duration_s <= 1.3 * rest_to_rest_bound_s(straight_m, v_max_mps=1.0, a_max_mps2=1.0)


def test_a_start_at_the_robot_radius_to_the_maps_millimetre_is_not_blocked():
    """A start whose clearance reads 0.0995 m keeps r = 0.1 m as the map says it (MapSlices' whole
    millimetres; the trajectory's own check allows that much): the dashboard's sim robot, replanned
    as it rose beside the unseen space above its look-around, failed start_blocked "0.10 m from
    ... unknown space" in a fresh-clone run. At 0.097 m it is blocked, and says so to the mm."""
    camera, goal = np.array([1.6, 1.5, 0.75]), np.array([3.5, 1.0, 0.75])
    grid = InflatedGrid.from_states(clear_body(room_with_unseen_disc(), [camera_at(camera)]), np.zeros(3), CELL,
                                    GridParams())  # fmt: skip

    def start_at(clearance_m: float) -> np.ndarray:  # on the line from the camera into the disc
        near, far = 0.0, 0.3  # clearance falls from 0.13 m to below 0 along it
        for _ in range(40):
            mid = (near + far) / 2
            near, far = (mid, far) if grid.surface_distance.sample((camera - [mid, 0, 0])[None])[0][0] >= clearance_m \
                else (near, mid)  # fmt: skip
        return camera - [near, 0, 0]

    path = plan_path(grid, start_at(0.0995), goal, params=PlannerParams(profile="fast"))
    assert path.verified and path.min_clearance_m >= RADIUS - 0.001
    with pytest.raises(PlanFailure) as failure:
        plan_path(grid, start_at(0.097), goal, params=PlannerParams(profile="fast"))
    assert failure.value.reason == "start_blocked" and "0.097 m" in str(failure.value)


def test_the_body_volume_covers_the_pose_trail_but_not_a_jump_or_a_seen_surface():
    origin, shape = np.zeros(3), (80, 60, 30)
    trail = BodyTrail(BodyParams(radius_m=0.15, max_trail_step_m=0.5))
    first = trail.swept_cells(camera_at([1.0, 1.0, 0.75]), origin_m=origin, shape=shape, cell_size_m=CELL)
    centres = (first + 0.5) * CELL
    # The cells the planner counts as within 0.15 m (centre distance less the half diagonal), only those.
    reach_m = 0.15 + CELL * np.sqrt(3) / 2
    assert np.linalg.norm(centres - [1.0, 1.0, 0.75], axis=1).max() <= reach_m
    every = (np.indices((80, 60, 30)).reshape(3, -1).T + 0.5) * CELL
    assert len(first) == np.sum(np.linalg.norm(every - [1.0, 1.0, 0.75], axis=1) <= reach_m)
    step = trail.swept_cells(camera_at([1.4, 1.0, 0.75]), origin_m=origin, shape=shape, cell_size_m=CELL)
    assert {(x, 20, 15) for x in range(19, 29)} <= {tuple(c) for c in step}  # the capsule between the poses
    jump = trail.swept_cells(camera_at([3.0, 2.0, 0.75]), origin_m=origin, shape=shape, cell_size_m=CELL)
    assert trail.jumps == 1 and np.abs((jump + 0.5) * CELL - [3.0, 2.0, 0.75]).max() <= 0.2  # the sphere only
    offset = BodyTrail(BodyParams(centre_in_camera_m=(0.0, 0.0, -0.3)))  # the body 0.3 m behind the lens
    behind = offset.swept_cells(camera_at([2.0, 1.5, 0.75]), origin_m=origin, shape=shape, cell_size_m=CELL)
    np.testing.assert_allclose(((behind + 0.5) * CELL).mean(axis=0), [2.0, 1.5, 0.45], atol=0.03)
    assert len(BodyTrail(BodyParams(radius_m=0.0)).swept_cells(camera_at([1, 1, 1]), origin_m=origin, shape=shape,
                                                                cell_size_m=CELL)) == 0  # fmt: skip

    states = room_with_unseen_disc()
    states[33, 28:33, 13:18] = MapSlices.OCCUPIED  # depth saw a surface inside the body volume
    cleared = clear_body(states, [camera_at([1.6, 1.5, 0.75])])
    assert cleared[33, 30, 15] == MapSlices.OCCUPIED and cleared[32, 30, 15] == MapSlices.FREE


def test_capsule_cells_stay_inside_the_grid():
    cells = capsule_cells(np.array([0.02, 0.02, 0.02]), np.array([0.02, 0.02, 0.02]), 0.15, origin_m=np.zeros(3),
                          shape=(10, 10, 10), cell_size_m=CELL)  # fmt: skip
    assert cells.min() >= 0 and cells.max() < 10 and len(cells) > 0


def test_a_start_in_a_free_pocket_of_its_own_leaves_it_through_a_gap_the_robot_fits():
    """The hall's last pose: the start's free cells are a pocket cut off from the room by the margin
    around unseen space, through a gap 0.3 m wide (wider than the robot, narrower than its margin)."""
    states = np.full((80, 60, 30), MapSlices.FREE, np.uint8)
    states[[0, -1], :, :] = states[:, [0, -1], :] = states[:, :, [0, -1]] = MapSlices.OCCUPIED
    states[20:33, 20, :] = states[20:33, 40, :] = states[20, 20:41, :] = MapSlices.UNKNOWN  # x 1.0-1.6, y 1.0-2.0
    states[32, 20:41, :] = MapSlices.UNKNOWN
    states[32, 27:33, :] = MapSlices.FREE  # the gap: y 1.35-1.65
    grid = InflatedGrid.from_states(states, np.zeros(3), CELL, GridParams())
    start = np.array([1.3, 1.5, 0.75])
    goal = np.array([3.0, 1.5, 0.75])
    assert not grid.blocked[grid.cell_of(start)]
    assert grid.components[grid.cell_of(start)] != grid.components[grid.cell_of(goal)]  # a pocket of its own
    path = plan_path(grid, start, goal, params=PlannerParams(profile="fast"))
    assert path.planner == "fast" and path.verified
    np.testing.assert_allclose(path.points_world_m[[0, -1]], [start, goal])
    box = (np.array([3.4, 1.2, 0.0]), np.array([3.8, 1.8, 1.2]))  # an object beyond the gap
    approach = plan_path(grid, start, box[0] + 0.2, params=PlannerParams(profile="fast"), goal_box_world_m=box)
    assert approach.verified and approach.goal_world_m[0] < 3.4
    with pytest.raises(PlanFailure) as paper:  # the paper's projection stays in the pocket
        plan_path(grid, start, goal, params=PlannerParams(profile="paper"))
    assert paper.value.reason == "goal_unreachable"
