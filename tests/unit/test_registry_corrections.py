"""The registry follows a SLAM system's pose corrections (ObjectRegistry.follow_corrections,
liftnav/pose_corrections.py): the observations of the frames a correction moved move with them,
and so does the object they form, its id, evidence and state kept; the stored history is
rewritten with them."""

import numpy as np
import pytest

from liftnav.messages import PoseCorrection
from liftnav.pose_corrections import CorrectionDeltas
from services.lifter.pose_track import PoseTrack
from services.lifter.registry import ObjectRegistry, RegistryParams
from services.lifter.store import RegistryStore
from tests.unit.test_object_evidence import drive


def _shifted(x_m: float) -> np.ndarray:
    pose = np.eye(4)
    pose[0, 3] = x_m
    return pose


def test_an_object_moves_with_the_frames_it_was_seen_in_and_keeps_its_id(tmp_path):
    registry = ObjectRegistry(RegistryParams())
    drive(registry, 2, phantom_frame=None)  # 48 frames, stamps 0 .. 4.7 s
    (tv,) = registry.instances()
    stamps = sorted(o.stamp_ns for o in registry.history("tv"))
    before_x_m = np.mean([o.point_world_m[0] for o in registry.history("tv")])
    store = RegistryStore(tmp_path / "registry.sqlite")
    store.save(registry)
    # every frame's pose was 0.3 m off in x: corrected at the first and the last frame
    deltas = CorrectionDeltas([stamps[0], stamps[-1]], [np.eye(4), np.eye(4)], [_shifted(0.3), _shifted(0.3)])
    version = registry.version
    assert registry.follow_corrections(deltas) == len(stamps)
    (moved,) = registry.instances()
    assert (moved.id, moved.label, moved.confirmed, moved.observations) == (tv.id, "tv", True, tv.observations)
    assert moved.looks == tv.looks and moved.support == tv.support
    np.testing.assert_allclose(moved.centroid_world_m, tv.centroid_world_m + [0.3, 0, 0], atol=1e-9)
    assert registry.version == version + 1
    store.save(registry)
    store.close()
    restored = ObjectRegistry(RegistryParams())
    RegistryStore(tmp_path / "registry.sqlite").load_into(restored)
    stored = np.array([o.point_world_m for o in restored.history("tv")])
    assert len(stored) == len(stamps)
    assert stored[:, 0].mean() == pytest.approx(before_x_m + 0.3)  # the stored history moved too
    (again,) = restored.instances()
    np.testing.assert_allclose(again.centroid_world_m, moved.centroid_world_m, atol=1e-6)


def test_only_the_frames_between_the_corrections_move():
    registry = ObjectRegistry(RegistryParams())
    drive(registry, 2, phantom_frame=None)
    before = {o.stamp_ns: o.point_world_m.copy() for o in registry.history("tv")}
    stamps = sorted(before)
    middle = stamps[len(stamps) // 2]
    deltas = CorrectionDeltas([stamps[0], middle], [np.eye(4), np.eye(4)], [_shifted(0.2), _shifted(0.2)])
    moved = registry.follow_corrections(deltas)
    assert moved == sum(1 for s in stamps if s <= middle)
    for obs in registry.history("tv"):
        expected = before[obs.stamp_ns] + ([0.2, 0, 0] if obs.stamp_ns <= middle else 0)
        np.testing.assert_allclose(obs.point_world_m, expected, atol=1e-9)
    assert registry.follow_corrections(CorrectionDeltas([], [], [])) == 0


def test_the_pose_track_names_frames_by_id_or_by_their_nearest_stamp_within_a_millisecond():
    track = PoseTrack(max_frames=3)
    for i in range(5):
        track.add(i, i * 10**8, _shifted(float(i)))
    assert len(track) == 3  # the oldest two forgotten (frame 0, named last below)
    corrections = [PoseCorrection(frame_id=3, stamp_ns=0, world_from_camera=_shifted(3.5).tolist()),  # by id
                   PoseCorrection(stamp_ns=4 * 10**8 + 400_000, world_from_camera=_shifted(4.5).tolist()),  # 0.4 ms
                   PoseCorrection(stamp_ns=2 * 10**8 + 5_000_000, world_from_camera=np.eye(4).tolist()),  # 5 ms off
                   PoseCorrection(frame_id=0, stamp_ns=0, world_from_camera=np.eye(4).tolist())]  # fmt: skip
    deltas = track.deltas(corrections)
    assert deltas.stamps_ns == [3 * 10**8, 4 * 10**8]
    assert deltas.at(3 * 10**8)[0, 3] == pytest.approx(0.5) and deltas.at(10**8) is None
