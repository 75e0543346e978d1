"""The simulated robot's body: a planned trajectory flown at its own timing within the limits,
braking to rest within a_max, a look-around in place."""

import numpy as np
import pytest

from liftnav_tools.sim.body import Body, BodyLimits, Mode
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlannerParams, plan_path
from tests.conftest import box_room_states

DT_S = 0.02
LIMITS = BodyLimits()


def fly(body: Body, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """(positions, velocities) after each step."""
    positions, velocities = [], []
    for _ in range(int(round(seconds / DT_S))):
        body.step(DT_S)
        positions.append(body.position_m.copy())
        velocities.append(body.velocity_mps.copy())
    return np.array(positions), np.array(velocities)


def test_a_planned_trajectory_is_flown_at_its_timing_within_v_max_and_a_max():
    """Around the pillar of a walled room, the planner's own trajectory (timed by its v_max / a_max,
    the body's too): the body keeps to where the trajectory says it should be at each moment."""
    grid = InflatedGrid.from_states(box_room_states(), np.zeros(3), 0.05, GridParams())
    path = plan_path(grid, [0.4, 1.25, 0.75], [2.6, 1.25, 0.75], params=PlannerParams(profile="fast"))
    body = Body(path.points_world_m[0], limits=LIMITS)
    body.follow(path.points_world_m, path.times_s)
    duration_s = float(path.times_s[-1] - path.times_s[0])
    positions, velocities = fly(body, duration_s + 3.0)
    t = DT_S * np.arange(1, len(positions) + 1)
    flown = t <= duration_s
    reference = np.column_stack([np.interp(t[flown], path.times_s - path.times_s[0], c) for c in path.points_world_m.T])
    error_m = np.linalg.norm(positions[flown] - reference, axis=1)
    assert error_m.max() < 0.025, f"off the trajectory by up to {error_m.max():.3f} m"
    speeds = np.linalg.norm(velocities, axis=1)
    accelerations = np.linalg.norm(np.diff(velocities, axis=0), axis=1) / DT_S
    assert speeds.max() <= LIMITS.v_max_mps + 1e-9 and speeds.max() > 0.5 * LIMITS.v_max_mps
    assert accelerations.max() <= LIMITS.a_max_mps2 + 1e-6
    assert body.mode is Mode.IDLE and body.at_rest
    assert np.linalg.norm(body.position_m - path.points_world_m[-1]) < 0.01
    rested = t[np.argmax((t > duration_s) & (speeds < 0.01))]
    assert rested - duration_s < 1.5, f"at rest {rested - duration_s:.2f} s after the trajectory's end"


def test_a_brake_stops_the_body_within_a_max_where_it_is():
    body = Body([0.0, 0.0, 1.0], limits=LIMITS)
    body.follow(np.array([[0.0, 0.0, 1.0], [10.0, 0.0, 1.0]]), np.array([0.0, 10.0]))
    fly(body, 3.0)
    assert body.speed_mps == pytest.approx(1.0, abs=0.05)
    braked_at_m, speed = body.position_m.copy(), body.speed_mps
    body.brake()
    positions, velocities = fly(body, 2.0)
    decelerations = np.linalg.norm(np.diff(np.vstack([[speed, 0, 0], velocities]), axis=0), axis=1) / DT_S
    assert decelerations.max() <= LIMITS.a_max_mps2 + 1e-6
    stopped = np.flatnonzero(np.linalg.norm(velocities, axis=1) == 0)[0]
    assert DT_S * (stopped + 1) <= speed / LIMITS.a_max_mps2 + 2 * DT_S  # as fast as a_max allows
    assert np.linalg.norm(body.position_m - braked_at_m) == pytest.approx(speed**2 / (2 * LIMITS.a_max_mps2), abs=0.03)
    assert body.mode is Mode.IDLE and np.allclose(positions[-1], positions[stopped])


def test_a_look_around_turns_once_in_place_and_the_camera_follows_the_heading():
    body = Body([1.0, 2.0, 1.0], yaw_rad=0.3, limits=LIMITS)
    body.look_around()
    yaws = []
    for _ in range(int(2 * np.pi / LIMITS.yaw_rate_radps / DT_S) + 5):
        body.step(DT_S)
        yaws.append(body.yaw_rad)
    assert body.mode is Mode.IDLE and np.allclose(body.position_m, [1.0, 2.0, 1.0])
    assert np.sum(np.abs(np.diff(np.unwrap(yaws)))) == pytest.approx(2 * np.pi - DT_S * LIMITS.yaw_rate_radps, abs=0.03)
    camera = body.world_from_camera(pitch_rad=-0.3)
    forward = camera[:3, 2]  # the OpenCV camera's z axis
    assert forward[2] == pytest.approx(np.sin(-0.3)) and np.allclose(camera[:3, 3], body.position_m)
    assert np.arctan2(forward[1], forward[0]) == pytest.approx(body.yaw_rad)


def test_a_look_around_that_rises_turns_at_both_heights_and_ends_at_rest_within_the_limits():
    body = Body([1.0, 2.0, 1.0], limits=LIMITS)
    body.look_around(rise_m=0.3)
    turn_steps = int(2 * np.pi / LIMITS.yaw_rate_radps / DT_S)
    yaws, heights = [], []
    for _ in range(3 * turn_steps):
        body.step(DT_S)
        yaws.append(body.yaw_rad)
        heights.append(body.position_m[2])
    yaws, heights = np.unwrap(yaws), np.array(heights)
    low, high = heights < 1.01, heights > 1.29
    assert np.ptp(yaws[low]) > 2 * np.pi - 0.05 and np.ptp(yaws[high]) > 2 * np.pi - 0.05  # a whole turn at each
    assert body.mode is Mode.IDLE and body.at_rest
    np.testing.assert_allclose(body.position_m, [1.0, 2.0, 1.3], atol=0.01)
    body.look_around(rise_m=0.3)
    positions, velocities = fly(body, 3 * turn_steps * DT_S)
    assert np.abs(positions[:, :2] - [1.0, 2.0]).max() < 1e-9  # straight up
    accelerations = np.linalg.norm(np.diff(velocities, axis=0), axis=1) / DT_S
    assert accelerations.max() <= LIMITS.a_max_mps2 + 1e-6
