"""A plan from a robot in motion (planning.carry_on): the trajectory starts at the robot's speed
along its velocity, carries on for its braking distance, and keeps v_max and a_max."""

import numpy as np
import pytest

from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlannerParams, carry_on, plan_path, warm_up
from services.planner.time_optimal import time_optimal_times_s
from tests.conftest import box_room_states


@pytest.fixture(scope="module")
def grid() -> InflatedGrid:
    warm_up(["fast"])
    return InflatedGrid.from_states(box_room_states(), np.zeros(3), 0.05, GridParams())


def test_a_straight_path_timed_from_speed_cruises_then_brakes_to_rest():
    points = np.c_[np.linspace(0.0, 2.0, 101), np.zeros(101), np.zeros(101)]
    assert time_optimal_times_s(points, v_max_mps=1.0, a_max_mps2=1.0)[-1] == pytest.approx(3.0, abs=0.01)
    # at 1 m/s already: 1.5 m at 1 m/s, then 0.5 m braking in 1 s
    assert time_optimal_times_s(points, v_max_mps=1.0, a_max_mps2=1.0, start_speed_mps=1.0)[-1] == pytest.approx(
        2.5, abs=0.01
    )


def test_carry_on_is_the_braking_distance_along_the_velocity():
    carry, speed = carry_on([1.0, 1.0, 0.5], [0.0, 0.8, 0.0], a_max_mps2=1.0)
    assert speed == pytest.approx(0.8)
    np.testing.assert_allclose(carry[-1], [1.0, 1.0 + 1.1 * 0.8**2 / 2, 0.5])
    rest, zero = carry_on([1.0, 1.0, 0.5], [0.0, 0.01, 0.0], a_max_mps2=1.0)
    assert zero == 0.0 and len(rest) == 1


@pytest.mark.parametrize("velocity", [[0.0, 0.9, 0.0], [0.0, -0.9, 0.0], [-0.7, 0.0, 0.0]])
def test_a_plan_from_motion_starts_at_its_speed_and_keeps_the_limits(grid, velocity):
    params = PlannerParams()
    path = plan_path(grid, [0.6, 1.25, 0.75], [2.5, 1.25, 0.75], params=params, start_velocity_world_mps=velocity)
    assert path.verified
    points, times = path.points_world_m, path.times_s
    direction = (points[1] - points[0]) / np.linalg.norm(points[1] - points[0])
    np.testing.assert_allclose(direction, np.asarray(velocity) / np.linalg.norm(velocity), atol=1e-9)
    first_speed = np.linalg.norm(points[1] - points[0]) / (times[1] - times[0])
    assert first_speed == pytest.approx(np.linalg.norm(velocity), rel=0.02)
    speeds = np.linalg.norm(np.diff(points, axis=0), axis=1) / np.diff(times)
    assert speeds.max() <= params.v_max_mps * 1.01
    mid_times = (times[:-1] + times[1:]) / 2
    tangential = np.abs(np.diff(speeds) / np.diff(mid_times))
    assert np.percentile(tangential, 99) <= params.a_max_mps2 * 1.1
