"""The TSDF and the planning grid on a plane: analytic ground truth (nvblox-style primitive tests)."""

import numpy as np
import pytest

from liftnav.messages import MapSlices
from services.mapper.free_space import free_space_samples
from services.mapper.mapping import Mapper
from services.mapper.occupancy import PlanningGrid
from services.mapper.tsdf import TsdfMap, TsdfParams

W, H = 160, 120
CAMERA = np.array([[100.0, 0, 79.5], [0, 100.0, 59.5], [0, 0, 1]])
PLANE_Z_M = 2.0  # the camera at the origin looks along +z (identity pose) at a plane z = 2


def plane_depth():
    return np.full((H, W), PLANE_Z_M, np.float32)


def test_tsdf_of_a_plane_has_its_zero_crossing_at_the_plane():
    tsdf = TsdfMap(TsdfParams(block_count=2000))
    for _ in range(3):
        blocks = tsdf.integrate(plane_depth(), CAMERA, np.eye(4))
    keys, sdf_m, weight = tsdf.block_voxels(blocks)
    r = tsdf.params.block_resolution
    local = np.indices((r, r, r)).transpose(1, 2, 3, 0)[..., ::-1]  # [z, y, x] -> (x, y, z) per voxel
    z_m = ((keys[:, None, None, None, :] * r + local) * tsdf.params.voxel_size_m)[..., 2]
    observed = weight > 0
    expected = PLANE_Z_M - z_m  # signed distance along the viewing ray, positive in front
    near = observed & (np.abs(expected) < 0.1)
    assert near.sum() > 1000
    np.testing.assert_allclose(sdf_m[near], expected[near], atol=0.011)


def test_raycast_fused_depth_matches_the_plane():
    tsdf = TsdfMap(TsdfParams(block_count=2000))
    tsdf.integrate(plane_depth(), CAMERA, np.eye(4))
    depth = tsdf.raycast_depth(CAMERA, np.eye(4), W, H)
    valid = depth > 0
    assert valid.mean() > 0.95
    np.testing.assert_allclose(np.median(depth[valid]), PLANE_Z_M, atol=0.01)


def test_free_space_samples_stop_short_of_the_surface():
    points = free_space_samples(plane_depth(), CAMERA, np.eye(4), stride_px=8, step_m=0.05, stop_short_m=0.1)
    assert points[:, 2].max() < PLANE_Z_M - 0.1 + 1e-6
    assert points[:, 2].min() == 0.0


def test_planning_grid_marks_the_plane_occupied_and_the_space_before_it_free():
    mapper = Mapper(
        TsdfParams(block_count=2000),
        planning_cell_m=0.05,
        bounds_min_m=(-2, -2, -0.4),
        bounds_max_m=(2, 2, 3),
        carve_stride_px=2,
    )
    for _ in range(2):
        mapper.integrate_frame(plane_depth(), CAMERA, np.eye(4))
    assert mapper.update_grid()
    states = mapper.grid.states()
    cells, inside = mapper.grid.cell_index(np.array([[0.0, 0.0, 2.01], [0.0, 0.0, 1.0], [0.0, 0.0, 2.5]]))
    assert inside.all()
    plane, before, behind = (states[tuple(c)] for c in cells)
    assert plane == MapSlices.OCCUPIED
    assert before == MapSlices.FREE
    assert behind == MapSlices.UNKNOWN  # never seen: beyond the truncation band
    assert not mapper.update_grid()  # nothing new fused


def test_grid_must_align_with_tsdf_blocks():
    with pytest.raises(ValueError, match="whole number"):
        PlanningGrid(
            bounds_min_m=(0, 0, 0), bounds_max_m=(1, 1, 1), cell_size_m=0.05, tsdf_voxel_m=0.02, block_resolution=16
        )
