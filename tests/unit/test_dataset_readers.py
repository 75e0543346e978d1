"""The three dataset layouts, written small by the tests themselves from a rendered world."""

import json

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liftnav.images import decode_uint16_png
from liftnav.messages import CameraIntrinsics
from liftnav_tools.datasets import RedwoodDataset, TumDataset, open_dataset
from liftnav_tools.sim.camera_path import station_path
from liftnav_tools.sim.render import Renderer


@pytest.fixture(scope="module")
def rendered(demo_world):
    """Three 640 x 480 frames of the demo world with the freiburg1 camera."""
    intrinsics = CameraIntrinsics(width_px=640, height_px=480, fx_px=517.3, fy_px=516.5, cx_px=318.6, cy_px=255.3)
    renderer = Renderer(demo_world)
    poses = station_path(demo_world.camera_stations, n_frames=3)
    return intrinsics, poses, [renderer.render(p, intrinsics) for p in poses]


def write_tum(root, poses, frames):
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    rgb, depth, truth = ["# color images"], ["# depth maps"], ["# timestamp tx ty tz qx qy qz qw"]
    for i, (pose, frame) in enumerate(zip(poses, frames)):
        stamp = 1305031102.0 + i * 0.1
        cv2.imwrite(str(root / f"rgb/{stamp:.6f}.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(root / f"depth/{stamp + 0.01:.6f}.png"), np.round(frame.depth_m * 5000).astype(np.uint16))
        rgb.append(f"{stamp:.6f} rgb/{stamp:.6f}.png")
        depth.append(f"{stamp + 0.01:.6f} depth/{stamp + 0.01:.6f}.png")  # 10 ms later: still associated
        q = Rotation.from_matrix(pose[:3, :3]).as_quat()
        truth.append(f"{stamp - 0.005:.4f} " + " ".join(f"{v:.9f}" for v in [*pose[:3, 3], *q]))
    rgb.append("1305031199.000000 rgb/lonely.png")  # no depth near it: not a frame
    for name, lines in (("rgb.txt", rgb), ("depth.txt", depth), ("groundtruth.txt", truth)):
        (root / name).write_text("\n".join(lines) + "\n")


def write_redwood(root, intrinsics, poses, frames):
    (root / "color").mkdir(parents=True)
    (root / "depth").mkdir()
    log = []
    for i, (pose, frame) in enumerate(zip(poses, frames)):
        cv2.imwrite(str(root / f"color/{i:06d}.jpg"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(root / f"depth/{i:06d}.png"), np.round(frame.depth_m * 1000).astype(np.uint16))
        log += [f"{i} {i} {i + 1}", *(" ".join(f"{v:.9f}" for v in row) for row in pose)]
    (root / "trajectory.log").write_text("\n".join(log) + "\n")
    matrix = intrinsics.matrix().reshape(-1, order="F").tolist()
    (root / "camera_intrinsic.json").write_text(json.dumps({"width": 640, "height": 480, "intrinsic_matrix": matrix}))


def check(dataset, intrinsics, poses, frames, *, scale):
    assert len(dataset) == 3
    for i, frame in enumerate(dataset):
        assert frame.frame_id == i
        np.testing.assert_allclose(frame.world_from_camera, poses[i], atol=1e-6)
        assert frame.intrinsics == intrinsics
        assert frame.depth_scale_per_m == scale
        depth_m = decode_uint16_png(frame.depth_png) / scale
        np.testing.assert_allclose(depth_m, frames[i].depth_m, atol=0.6 / scale)
        assert frame.color


def test_tum_layout_is_associated_by_timestamp(tmp_path, rendered):
    intrinsics, poses, frames = rendered
    root = tmp_path / "rgbd_dataset_freiburg1_demo"
    write_tum(root, poses, frames)
    dataset = open_dataset(root)
    assert isinstance(dataset, TumDataset)
    check(dataset, intrinsics, poses, frames, scale=5000.0)


def test_tum_intrinsics_follow_the_camera_named_by_the_folder(tmp_path, rendered, caplog):
    _, poses, frames = rendered
    write_tum(tmp_path / "rgbd_dataset_freiburg3_x", poses, frames)
    with caplog.at_level("WARNING"):
        assert TumDataset(tmp_path / "rgbd_dataset_freiburg3_x").intrinsics.fx_px == 535.4
    assert not caplog.records  # a published calibration is no guess
    write_tum(tmp_path / "mine", poses, frames)
    with caplog.at_level("WARNING"):
        assert TumDataset(tmp_path / "mine").intrinsics.fx_px == 525.0
    (warning,) = caplog.records
    assert "no intrinsics file in the folder or its parent" in warning.getMessage()
    assert "the ROS default" in warning.getMessage() and "--intrinsics FILE" in warning.getMessage()


def test_intrinsics_one_level_up_in_open3ds_own_file_are_found(tmp_path, rendered, caplog):
    """As Open3D's ICL-NUIM test sequence keeps them: camera_primesense.json beside the sequence
    folders, written here by Open3D itself."""
    import open3d as o3d

    intrinsics, poses, frames = rendered
    sequence = tmp_path / "icl_nuim" / "living_room_0"
    write_redwood(sequence, intrinsics, poses, frames)
    (sequence / "camera_intrinsic.json").unlink()
    camera = o3d.camera.PinholeCameraIntrinsic(640, 480, 517.3, 516.5, 318.6, 255.3)
    assert o3d.io.write_pinhole_camera_intrinsic(str(tmp_path / "icl_nuim" / "camera_primesense.json"), camera)
    with caplog.at_level("WARNING"):
        dataset = open_dataset(sequence)
    assert not caplog.records
    check(dataset, intrinsics, poses, frames, scale=1000.0)


def test_a_redwood_folder_without_intrinsics_warns_and_the_user_can_say_them(tmp_path, rendered, caplog):
    from liftnav_tools.datasets import CameraOverrides

    intrinsics, poses, frames = rendered
    write_redwood(tmp_path / "r", intrinsics, poses, frames)
    (tmp_path / "r" / "camera_intrinsic.json").unlink()
    with caplog.at_level("WARNING"):
        assert open_dataset(tmp_path / "r").intrinsics.fx_px == 525.0
    assert "using the PrimeSense default (fx 525.0" in caplog.records[0].getMessage()
    mine = tmp_path / "calibration.json"  # the plain form, with a depth scale
    mine.write_text(json.dumps({"width": 640, "height": 480, "fx": 517.3, "fy": 516.5, "cx": 318.6, "cy": 255.3}))
    caplog.clear()
    with caplog.at_level("WARNING"):
        dataset = open_dataset(tmp_path / "r", CameraOverrides(intrinsics_file=mine, depth_scale_per_m=1000.0))
    assert not caplog.records and dataset.intrinsics == intrinsics
    check(dataset, intrinsics, poses, frames, scale=1000.0)
    scaled = open_dataset(tmp_path / "r", CameraOverrides(depth_scale_per_m=2000.0))
    assert scaled[0].depth_scale_per_m == 2000.0
    mine.write_text('{"fx": 1}')
    with pytest.raises(ValueError, match="holds no camera intrinsics LiftNav reads"):
        open_dataset(tmp_path / "r", CameraOverrides(intrinsics_file=mine))


def test_redwood_layout(tmp_path, rendered):
    intrinsics, poses, frames = rendered
    write_redwood(tmp_path / "redwood", intrinsics, poses, frames)
    dataset = open_dataset(tmp_path / "redwood")
    assert isinstance(dataset, RedwoodDataset)
    check(dataset, intrinsics, poses, frames, scale=1000.0)


def test_redwood_refuses_mismatched_counts(tmp_path, rendered):
    intrinsics, poses, frames = rendered
    write_redwood(tmp_path / "r", intrinsics, poses, frames)
    (tmp_path / "r" / "depth" / "000002.png").unlink()
    with pytest.raises(ValueError, match="one to one"):
        RedwoodDataset(tmp_path / "r")
