"""The 3DGS .ply: the standard property order, read back by Open3D's own PLY reader, and
reloaded into Gaussians that render the same picture."""

import numpy as np
import open3d as o3d
import pytest
import torch

from services.splatter.ply import PROPERTIES, load_ply, save_ply
from services.splatter.torch_rasterizer import render
from tests.unit.test_torch_rasterizer import scene


def test_a_saved_splat_is_the_standard_layout_and_reloads_to_the_same_render(tmp_path):
    gaussians, camera = scene(40, seed=5, dtype=torch.float32)
    path = save_ply(gaussians, tmp_path / "splat.ply")
    header = path.read_bytes().split(b"end_header\n")[0].decode().splitlines()
    assert header[:3] == ["ply", "format binary_little_endian 1.0", "element vertex 40"]
    assert [line.split()[-1] for line in header[3:]] == list(PROPERTIES)
    cloud = o3d.t.io.read_point_cloud(str(path))  # Open3D's reader, which knows the 3DGS layout
    np.testing.assert_allclose(cloud.point["positions"].numpy(), gaussians.means.numpy(), atol=1e-6)
    np.testing.assert_allclose(cloud.point["rot"].numpy(), gaussians.quaternions.numpy(), atol=1e-6)
    np.testing.assert_allclose(cloud.point["opacity"].numpy()[:, 0], gaussians.opacity_logits.numpy(), atol=1e-6)
    np.testing.assert_allclose(cloud.point["scale"].numpy(), gaussians.log_scales.exp().numpy(), rtol=1e-5)  # exp'd
    again = load_ply(path)
    np.testing.assert_allclose(render(again, camera).rgb.numpy(), render(gaussians, camera).rgb.numpy(), atol=1e-6)


def test_a_ply_that_is_not_a_splat_is_refused_with_a_sentence(tmp_path):
    o3d.io.write_point_cloud(
        str(tmp_path / "points.ply"), o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.eye(3)))
    )
    with pytest.raises(ValueError, match="is not a 3DGS splat: it has no f_dc, opacity, scale, rot"):
        load_ply(tmp_path / "points.ply")
