"""Corrected poses fuse the map again (services/mapper/keyframes.py, refusion.py): the demo's
frames at poses drifting 5 % of the distance make a map whose surfaces stray from the room's;
the loop closures' corrections, applied to the keyframes and fused again, bring it back to what
the true poses make."""

import numpy as np
import pytest

from liftnav.images import decode_uint16_png
from liftnav.messages import MapSlices, PoseCorrection
from liftnav_tools.datasets import open_dataset
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.pose_drift import DriftingPoses, DriftParams
from services.mapper.keyframes import KeyframeParams, KeyframeStore
from services.mapper.mapping import Mapper
from services.mapper.refusion import refuse
from services.mapper.settings import MapperSettings

SETTINGS = MapperSettings(
    robot_id="robot1", bounds_min_m=(-1.0, -1.0, -0.5), bounds_max_m=(8.0, 8.0, 3.5), integrate_color=False
)


def _on_surface(mapper: Mapper, surface: SurfaceDistance) -> float:
    """The share of occupied planning cells whose centre lies within 5 cm of the room's surfaces
    (a cell's half-diagonal is 4.3 cm)."""
    grid = mapper.grid
    cells = np.argwhere(grid.states == MapSlices.OCCUPIED)
    return float(np.mean(surface(grid.origin_m + (cells + 0.5) * grid.cell_size_m) <= 0.05))


def _fly(frames, *, drift: DriftParams | None, correct: bool):
    """The frames fused at their true or drifted poses; with correct, each loop closure's
    corrections applied to the keyframes and the map fused again from them, the frames after
    fused into that one. (the map, the store, the refusions)"""
    mapper, store, refusions = Mapper.from_settings(SETTINGS), KeyframeStore(KeyframeParams()), []
    drifting = None if drift is None else DriftingPoses(drift)
    for frame in frames:
        pose = np.asarray(frame.world_from_camera)
        closure = None
        if drifting is not None:
            pose, closure = drifting.step(frame.frame_id, frame.frame_id * 10**8, pose)
        depth, K = decode_uint16_png(frame.depth_png), frame.intrinsics.matrix()
        mapper.integrate_frame(depth, frame.depth_scale_per_m, K, pose)
        mapper.clear_body(pose)
        mapper.carve(depth, frame.depth_scale_per_m, K, pose)
        store.add(frame.frame_id, frame.frame_id * 10**8, pose, K, depth, frame.depth_scale_per_m, None)
        if closure is not None and correct:
            applied = store.correct(closure.corrections)
            assert applied.named >= 2 and applied.moved >= applied.named - 1
            refused = refuse(lambda: Mapper.from_settings(SETTINGS), store.keyframes)
            mapper = refused.mapper
            refusions.append(refused)
    mapper.update_grid()
    return mapper, store, refusions


@pytest.fixture(scope="module")
def demo(demo_dataset, demo_world):
    vertices, triangles, _ = demo_world.mesh_arrays()
    return list(open_dataset(demo_dataset)), SurfaceDistance(vertices, triangles)


def test_a_drifted_map_fused_again_at_the_corrected_poses_lies_on_the_room_as_the_true_one(demo):
    frames, surface = demo
    drift = DriftParams(percent=5.0, seed=0)
    true, _, _ = _fly(frames, drift=None, correct=False)
    drifted, _, _ = _fly(frames, drift=drift, correct=False)
    corrected, store, refusions = _fly(frames, drift=drift, correct=True)
    on_true, on_drifted, on_corrected = (_on_surface(m, surface) for m in (true, drifted, corrected))
    assert len(refusions) == 2 and all(r.keyframes <= len(store) for r in refusions)
    assert on_drifted < on_true - 0.05, (on_true, on_drifted)  # the drift shows
    assert on_corrected >= on_true - 0.03, (on_true, on_drifted, on_corrected)  # and is gone


def test_keyframes_between_two_corrected_ones_move_with_the_one_before_and_the_rest_stay():
    store = KeyframeStore(KeyframeParams(min_step_m=0.1))
    depth = np.full((4, 4), 1000, np.uint16)
    for i in range(6):
        pose = np.eye(4)
        pose[0, 3] = 0.2 * i
        store.add(i, i * 10**8, pose, np.eye(3), depth, 1000.0, None)
    assert len(store) == 6
    shifted = [np.asarray(store.keyframes[i].world_from_camera).copy() for i in (1, 4)]
    shifted[0][1, 3] += 0.3
    shifted[1][1, 3] += 0.1
    applied = store.correct([PoseCorrection(frame_id=1, stamp_ns=10**8, world_from_camera=shifted[0].tolist()),
                             PoseCorrection(stamp_ns=4 * 10**8, world_from_camera=shifted[1].tolist())])  # fmt: skip
    assert (applied.named, applied.moved) == (2, 4) and applied.max_shift_m == pytest.approx(0.3)
    ys = [store.keyframes[i].world_from_camera[1, 3] for i in range(6)]
    assert ys == pytest.approx([0.0, 0.3, 0.3, 0.3, 0.1, 0.0])  # 2 and 3 with 1; 0 and 5 as they were
    unknown = store.correct([PoseCorrection(frame_id=99, stamp_ns=5, world_from_camera=np.eye(4).tolist())])
    assert (unknown.named, unknown.moved) == (0, 0)
    np.testing.assert_array_equal(store.keyframes[0].depth(), depth)


def test_a_full_store_thins_its_older_half_and_keeps_its_start():
    store = KeyframeStore(KeyframeParams(max_keyframes=10, min_step_m=0.1))
    for i in range(25):
        pose = np.eye(4)
        pose[0, 3] = 0.2 * i
        store.add(i, i, pose, np.eye(3), np.zeros((2, 2), np.uint16), 1000.0, None)
    ids = [k.frame_id for k in store.keyframes]
    assert len(store) <= 10 and ids[0] == 0 and ids[-1] == 24 and store.thinned == 25 - len(store)
    assert not store.add(25, 25, store.keyframes[-1].world_from_camera, np.eye(3), np.zeros((2, 2), np.uint16),
                         1000.0, None)  # fmt: skip  # not moved: not a keyframe
