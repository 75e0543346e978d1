"""The time-optimal timing against closed-form answers: a straight line's rest-to-rest time, a
circle's curvature speed limit sqrt(a R), and the limits held everywhere."""

import numpy as np
import pytest

from liftnav.polyline import resample
from liftnav_tools.evaluation import rest_to_rest_bound_s
from services.planner.time_optimal import speeds_mps, time_optimal_times_s


def finite_difference_limits(points, times):
    """(max speed, max |acceleration|) of a timed polyline, from segment velocities."""
    dt = np.diff(times)
    velocity = np.diff(points, axis=0) / dt[:, None]
    acceleration = np.diff(velocity, axis=0) / ((dt[:-1] + dt[1:]) / 2)[:, None]
    return np.linalg.norm(velocity, axis=1).max(), np.linalg.norm(acceleration, axis=1).max()


@pytest.mark.parametrize("length_m, expected_s", [(3.0, 3.0 / 0.8 + 0.8 / 0.5), (0.5, 2 * np.sqrt(0.5 / 0.5))])
def test_a_straight_line_takes_the_rest_to_rest_bound(length_m, expected_s):
    points = resample(np.array([[0.0, 0, 0], [length_m, 0, 0]]), 0.01)
    times = time_optimal_times_s(points, v_max_mps=0.8, a_max_mps2=0.5)
    assert rest_to_rest_bound_s(length_m, v_max_mps=0.8, a_max_mps2=0.5) == pytest.approx(expected_s)
    assert times[-1] == pytest.approx(expected_s, rel=0.01)
    speed, acceleration = finite_difference_limits(points, times)
    assert speed <= 0.8 * 1.001 and acceleration <= 0.5 * 1.02


def test_a_circle_is_run_at_the_curvature_limit_and_keeps_both_limits():
    radius_m, v_max, a_max = 0.5, 2.0, 1.0  # sqrt(a R) = 0.71 m/s < v_max: curvature-limited
    angle = np.linspace(0.0, 2 * np.pi, 1000)
    points = np.stack([radius_m * np.cos(angle), radius_m * np.sin(angle), np.zeros_like(angle)], axis=1)
    times = time_optimal_times_s(points, v_max_mps=v_max, a_max_mps2=a_max)
    speed = speeds_mps(points, times)
    assert speed.max() <= np.sqrt(a_max * radius_m) * 1.001
    assert speed[len(speed) // 2] == pytest.approx(np.sqrt(a_max * radius_m), rel=0.01)  # cruising at the limit
    _, acceleration = finite_difference_limits(points, times)
    assert acceleration <= a_max * 1.05


def test_a_corner_of_a_polyline_slows_the_robot_down():
    corner = resample(np.array([[0.0, 0, 0], [2.0, 0, 0], [2.0, 2.0, 0]]), 0.02)
    straight = resample(np.array([[0.0, 0, 0], [4.0, 0, 0]]), 0.02)
    corner_s = time_optimal_times_s(corner, v_max_mps=1.0, a_max_mps2=1.0)
    assert speeds_mps(corner, corner_s)[len(corner) // 2] < 0.2  # at the right angle
    assert corner_s[-1] > time_optimal_times_s(straight, v_max_mps=1.0, a_max_mps2=1.0)[-1]


def test_bad_paths_and_limits_are_refused():
    line = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    with pytest.raises(ValueError, match="positive"):
        time_optimal_times_s(line, v_max_mps=0.0, a_max_mps2=1.0)
    with pytest.raises(ValueError, match="N >= 2"):
        time_optimal_times_s(line[:1], v_max_mps=1.0, a_max_mps2=1.0)
    with pytest.raises(ValueError, match="non-finite"):
        time_optimal_times_s(np.array([[0.0, 0, 0], [np.nan, 0, 0]]), v_max_mps=1.0, a_max_mps2=1.0)


def test_a_repeated_point_still_gets_a_later_time_than_the_one_before():
    """A zero-length segment (the start twice, as an escape path can begin): times increase strictly."""
    points = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
    times = time_optimal_times_s(points, v_max_mps=1.0, a_max_mps2=1.0)
    assert np.all(np.diff(times) > 0) and times[0] == 0.0
    assert times[-1] == pytest.approx(2.0, abs=1e-3)  # 1 m from rest to rest at a_max = 1: 2 sqrt(L / a)
