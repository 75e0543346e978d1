"""Readers on recordings made by real sensors (shared/data/real): 7-Scenes (its colour registered
to its depth on the recording's own edges, its tilted world levelled), a RealSense SDK bag (depth
aligned to colour with the bag's extrinsic, one fixed pose)."""

import numpy as np
import pytest

from liftnav.images import decode_rgb, decode_uint16_png
from liftnav_tools.datasets import CameraOverrides, open_dataset
from liftnav_tools.datasets.realsense_bag import RealSenseBagDataset
from liftnav_tools.datasets.registration import colour_edge_distance, depth_edges
from liftnav_tools.datasets.seven_scenes import SevenScenesDataset
from tests.conftest import REAL_DATA

SEVEN_SCENES = REAL_DATA / "7scenes_redkitchen_seq01_500f"
REALSENSE_BAG = REAL_DATA / "realsense_d435_rosbag1" / "single_depth_color_640x480.bag"
GRAVITY_STATED = np.array([-0.009, 0.904, 0.427])  # the recording's source states it (its README)


def _edge_distance_px(frame) -> float:
    """Mean distance (capped at 10 px) of the frame's depth edges to its colour edges."""
    grey = decode_rgb(frame.color).mean(axis=2).astype(np.uint8)
    u, v = depth_edges(decode_uint16_png(frame.depth_png))
    return float(np.minimum(colour_edge_distance(grey)[v.astype(int), u.astype(int)], 10).mean())


def test_seven_scenes_reads_unmodified_with_colour_registered_to_depth():
    dataset = SevenScenesDataset(SEVEN_SCENES)
    assert len(dataset) == 500
    assert (dataset.intrinsics.fx_px, dataset.intrinsics.cx_px, dataset.depth_scale_per_m) == (585.0, 320.0, 1000.0)
    # The Kinect's colour camera (f ~ 525 px) sees about 10 % wider than its depth camera (585 px).
    assert 0.88 < dataset.registration.scale < 0.93
    assert dataset.registration.edge_distance_px < 0.7 * dataset.registration.unregistered_distance_px
    raw = SevenScenesDataset(SEVEN_SCENES, registered=True)
    frames = (25, 100, 175, 300, 475)  # frames the measurement did not take
    registered = np.mean([_edge_distance_px(dataset[i]) for i in frames])
    assert registered < 0.75 * np.mean([_edge_distance_px(raw[i]) for i in frames])  # measured: 3.3 against 5.3 px
    depth = decode_uint16_png(dataset[0].depth_png)
    assert depth.max() < 65535  # 65535 is no depth, handed on as 0


def test_seven_scenes_tilted_world_is_levelled_near_the_gravity_its_source_states():
    dataset = open_dataset(SEVEN_SCENES)
    up_recording = dataset.zup_from_world[2, :3]  # the recording's direction that became +z
    angle_deg = np.degrees(np.arccos(np.dot(up_recording, -GRAVITY_STATED / np.linalg.norm(GRAVITY_STATED))))
    assert angle_deg < 3.5  # measured: 2.45 deg; 25 deg from the nearest axis, so levelled, not snapped
    np.testing.assert_array_equal(open_dataset(SEVEN_SCENES).zup_from_world, dataset.zup_from_world)  # the same


def test_a_realsense_sdk_bag_plays_with_depth_aligned_to_colour_at_one_fixed_pose():
    bag = RealSenseBagDataset(REALSENSE_BAG)
    assert len(bag) == 1 and bag.intrinsics.fx_px > 600 and bag.depth_intrinsics.fx_px < 400
    np.testing.assert_allclose(bag.colour_from_depth[:3, 3], [0.0143, 0.0006, 0.0006], atol=2e-4)
    frame = bag[0]
    depth = decode_uint16_png(frame.depth_png)
    assert depth.shape == (480, 640) and np.mean(depth > 0) > 0.9
    np.testing.assert_array_equal(frame.world_from_camera, np.eye(4))
    unaligned = bag.colour_from_depth
    bag.colour_from_depth = np.eye(4)  # the depth camera taken as the colour camera
    assert _edge_distance_px(frame) < 0.6 * _edge_distance_px(bag[0])
    bag.colour_from_depth = unaligned
    assert open_dataset(REALSENSE_BAG)[0].depth_png == frame.depth_png  # open_dataset finds the SDK layout
    halved = RealSenseBagDataset(REALSENSE_BAG, CameraOverrides(depth_scale_per_m=2000.0))  # --depth-scale wins
    halved_depth = decode_uint16_png(halved[0].depth_png)  # re-projected at half the range: not pixel for pixel
    assert np.median(halved_depth[halved_depth > 0]) == pytest.approx(np.median(depth[depth > 0]) / 2, rel=0.03)
