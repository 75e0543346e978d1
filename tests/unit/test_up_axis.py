"""Gravity: a recording whose world frame does not have z up is turned so that it does, found
on its floor (`--up-axis auto`) or named; the map of a y-up copy is the z-up original's."""

import shutil

import numpy as np
import open3d as o3d
import pytest
from scipy.spatial.transform import Rotation

from benchmarks.pipeline import perceive
from liftnav_tools.datasets import UpAligned, open_dataset
from liftnav_tools.floor import estimate_up
from liftnav_tools.gravity import z_up_from, z_up_from_axis

Y_UP_FROM_Z_UP = np.linalg.inv(z_up_from_axis("y"))


def rotated_copy(dataset_dir, out_dir, new_from_zup: np.ndarray):
    """The Replica-layout dataset with every pose and the mesh in another frame: new_from_zup."""
    out_dir.mkdir()
    (out_dir / "results").symlink_to(dataset_dir / "results")
    for name in ("cam_params.json", "objects.json", "instances.json"):
        shutil.copy(dataset_dir / name, out_dir / name)
    poses = np.loadtxt(dataset_dir / "traj.txt").reshape(-1, 4, 4)
    lines = [" ".join(f"{v:.9f}" for v in (new_from_zup @ pose).reshape(-1)) for pose in poses]
    (out_dir / "traj.txt").write_text("\n".join(lines) + "\n")
    mesh = o3d.io.read_triangle_mesh(str(dataset_dir / "mesh.ply"))
    o3d.io.write_triangle_mesh(str(out_dir / "mesh.ply"), mesh.transform(new_from_zup))
    return out_dir


def test_a_y_up_copy_gives_the_z_up_originals_floor_plan_map(tmp_path, demo_dataset, demo_world):
    copy = rotated_copy(demo_dataset, tmp_path / "y-up", Y_UP_FROM_Z_UP)
    aligned = open_dataset(copy)  # --up-axis auto, the default
    assert isinstance(aligned, UpAligned) and "snapped to the world's y axis" in aligned.how
    np.testing.assert_allclose(aligned.zup_from_world, z_up_from_axis("y"), atol=1e-12)
    original = open_dataset(demo_dataset)
    assert not isinstance(original, UpAligned)  # z up already: read as it is
    for i in (0, 37, 119):
        np.testing.assert_allclose(aligned[i].world_from_camera, original[i].world_from_camera, atol=1e-7)
    assert not np.allclose(open_dataset(copy, up_axis="z")[0].world_from_camera, original[0].world_from_camera)
    maps = [perceive(d, bounds_m=demo_world.bounds_m(), lift=False).mapper.grid for d in (demo_dataset, copy)]
    assert maps[0].states.shape == maps[1].states.shape
    assert np.mean(maps[0].states == maps[1].states) >= 0.999
    named = open_dataset(copy, up_axis="y")
    np.testing.assert_allclose(named[5].world_from_camera, original[5].world_from_camera, atol=1e-7)


def test_a_tilted_recording_is_levelled_on_its_floor_not_snapped(tmp_path, demo_dataset):
    tilt = np.eye(4)
    tilt[:3, :3] = Rotation.from_euler("xy", [20, 10], degrees=True).as_matrix()
    copy = rotated_copy(demo_dataset, tmp_path / "tilted", tilt)
    estimate = estimate_up(open_dataset(copy, up_axis="z"))
    true_up = tilt[:3, :3] @ [0.0, 0.0, 1.0]
    assert np.degrees(np.arccos(np.clip(estimate.up_world @ true_up, -1, 1))) < 1.0
    assert "the floor" in estimate.how and "not snapped" in estimate.how
    levelled = open_dataset(copy)
    original = open_dataset(demo_dataset)
    # Up is restored, the heading about it is free: the poses' z rows (heights, tilts) are the original's.
    for i in (0, 60, 119):
        np.testing.assert_allclose(levelled[i].world_from_camera[2], original[i].world_from_camera[2], atol=0.05)


def test_the_rotation_takes_any_up_onto_z():
    for up in ([0, 1, 0], [0, -1, 0], [0, 0, -1], [1, 2, 3]):
        rotation = z_up_from(np.asarray(up, float))[:3, :3]
        np.testing.assert_allclose(rotation @ (np.asarray(up) / np.linalg.norm(up)), [0, 0, 1], atol=1e-12)
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="unknown up axis 'w'"):
        z_up_from_axis("w")
