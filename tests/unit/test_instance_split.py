"""Neighbours of one class stay separate instances: a cluster that one frame shows two
of is split; one object's observations, however scattered, are not; nor are two groups merged
for overlapping boxes when frames show them apart."""

import numpy as np

from services.lifter.instance_split import cannot_link, split_co_visible
from services.lifter.lifting import Observation


def observation(point, frame: int) -> Observation:
    point = np.asarray(point, float)
    return Observation("chair", 0.9, point, point - 0.2, point + 0.2, stamp_ns=frame, camera_world_m=None)


def test_a_cluster_two_frames_show_apart_is_split_into_its_chairs():
    rng = np.random.default_rng(0)
    left, right = np.array([1.0, 1.0, 0.45]), np.array([1.55, 1.0, 0.45])  # 0.1 m between 0.45 m chairs
    members = [observation(c + rng.normal(0, 0.06, 3), frame) for frame in range(20) for c in (left, right)]
    parts = split_co_visible(members, min_members=3)
    assert len(parts) == 2
    centres = sorted(np.mean([o.point_world_m for o in p], axis=0)[0] for p in parts)
    np.testing.assert_allclose(centres, [1.0, 1.55], atol=0.05)
    assert cannot_link(parts[0], parts[1])


def test_one_objects_scattered_observations_stay_one_instance():
    rng = np.random.default_rng(1)
    members = [observation([2.0, 1.0, 0.4] + rng.normal(0, 0.12, 3), frame) for frame in range(30)]
    assert len(split_co_visible(members, min_members=3)) == 1


def test_one_frame_with_a_stray_detection_does_not_forbid_a_merge():
    a = [observation([1.0, 1.0, 0.4], frame) for frame in range(10)]
    b = [observation([1.05, 1.0, 0.4], frame) for frame in range(10, 20)] + [observation([1.5, 1.0, 0.4], 3)]
    assert not cannot_link(a, b)  # one frame only: a detection k-means put on the wrong side
