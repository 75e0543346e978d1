"""Simulated odometry drift and loop closures (liftnav_tools/sim/pose_drift.py)."""

import numpy as np
import pytest

from liftnav.geometry import look_at
from liftnav_tools.sim.pose_drift import DriftingPoses, DriftParams


def _path(points_m: np.ndarray, spacing_m: float = 0.05) -> list[np.ndarray]:
    """Camera poses every spacing_m along a polyline at 1.2 m height, each looking along its leg."""
    poses = []
    for a, b in zip(points_m[:-1], points_m[1:]):
        steps = int(np.ceil(np.linalg.norm(b - a) / spacing_m))
        for t in np.arange(steps) / steps:
            at = np.append(a + t * (b - a), 1.2)
            poses.append(look_at(at, at + np.append(b - a, 0.0)))
    return poses


STRAIGHT = _path(np.array([[0.0, 0.0], [10.0, 0.0]]))
SQUARE = _path(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [0.0, 0.0], [1.0, 0.0]]))


def _fly(params: DriftParams, poses: list[np.ndarray]) -> tuple[list[np.ndarray], DriftingPoses]:
    drifting = DriftingPoses(params)
    reported = [drifting.step(i, i * 10**8, pose)[0] for i, pose in enumerate(poses)]
    return reported, drifting


def test_no_drift_reports_the_true_poses_and_closes_no_loop():
    reported, drifting = _fly(DriftParams(percent=0.0), SQUARE)
    np.testing.assert_allclose(np.stack(reported), np.stack(SQUARE), atol=1e-12)
    assert drifting.closures == []


def test_the_position_error_grows_with_the_distance_at_the_percentage_asked():
    errors = []
    for seed in range(8):
        reported, _ = _fly(DriftParams(percent=2.0, seed=seed), STRAIGHT)
        errors.append(np.linalg.norm(reported[-1][:3, 3] - STRAIGHT[-1][:3, 3]))
    assert 0.1 <= np.median(errors) <= 0.35 and max(errors) <= 0.5, errors  # 2 % of 10 m is 0.2 m
    assert np.linalg.norm(_fly(DriftParams(percent=5.0, seed=0), STRAIGHT)[0][-1][:3, 3] - STRAIGHT[-1][:3, 3]) > 0.3


def test_the_same_seed_drifts_the_same_and_another_seed_otherwise():
    first, _ = _fly(DriftParams(percent=2.0, seed=3), STRAIGHT)
    again, _ = _fly(DriftParams(percent=2.0, seed=3), STRAIGHT)
    other, _ = _fly(DriftParams(percent=2.0, seed=4), STRAIGHT)
    np.testing.assert_array_equal(first[-1], again[-1])
    assert not np.allclose(first[-1], other[-1])


def test_coming_back_to_the_start_closes_the_loop_with_the_true_poses_and_the_error_is_gone():
    drifting = DriftingPoses(DriftParams(percent=2.0, seed=1))
    reported = []
    for i, pose in enumerate(SQUARE):
        pose_reported, closure = drifting.step(i, i * 10**8, pose)
        reported.append(pose_reported)
        if closure is not None:
            break
    assert closure is not None, "no loop closed"
    assert closure.with_frame_id < 10 and closure.frame_id == len(reported) - 1  # back where it started
    assert 0.05 < closure.drift_m < 1.0  # 16 m at 2 %
    np.testing.assert_allclose(reported[-1], SQUARE[len(reported) - 1], atol=1e-12)  # right again from here
    ids = [c.frame_id for c in closure.corrections]
    assert ids == sorted(ids) and ids[0] == 0 and ids[-1] == closure.frame_id and len(ids) >= 60  # every 0.25 m
    for correction in closure.corrections:
        np.testing.assert_allclose(np.asarray(correction.world_from_camera), SQUARE[correction.frame_id])
        assert correction.stamp_ns == correction.frame_id * 10**8
    before = closure.corrections[-2].frame_id
    assert np.linalg.norm(reported[before][:3, 3] - SQUARE[before][:3, 3]) > 0.05  # what was reported drifted


@pytest.mark.parametrize("bad", [dict(percent=-1.0), dict(percent=80.0), dict(loop_radius_m=0.0)])
def test_drift_settings_out_of_range_are_refused_with_the_setting_named(bad):
    with pytest.raises(ValueError, match=next(iter(bad)).split("_")[0]):
        DriftParams(**bad)
