"""What rays see through is cleared from the map (a person who walked off, a chair moved), and a
surface that stays is kept, also where rays graze it: analytic scenes on the camera's axis."""

import numpy as np

from liftnav.geometry import look_at
from liftnav.messages import MapSlices
from tests.unit.test_tsdf import CAMERA, GREY, PLANE_Z_M, SCALE, H, W, plane_depth, plane_mapper

SLAB_Z_M = 1.0  # something stood 1 m in front of the camera, the plane 2 m behind it


def slab_depth() -> np.ndarray:
    """The plane with a slab standing in the middle of the view, 1 m from the camera."""
    depth = plane_depth()
    depth[40:80, 60:100] = SLAB_Z_M * SCALE
    return depth


def clear(mapper, depth: np.ndarray, pose: np.ndarray) -> int:
    """What the mapper service does at carve time: candidates on the grid's side, then the TSDF's."""
    return mapper.clear_seen_through(mapper.seen_through_candidates(depth, SCALE, CAMERA, pose), pose[:3, 3])


def occupied_cells_near(mapper, z_m: float) -> int:
    """Occupied planning cells within 0.1 m of depth z_m, on the camera's axis (|x|, |y| < 0.15 m)."""
    grid = mapper.grid
    centres = grid.origin_m + (np.argwhere(grid.states == MapSlices.OCCUPIED) + 0.5) * grid.cell_size_m
    near = (np.abs(centres[:, 2] - z_m) < 0.1) & (np.abs(centres[:, 0]) < 0.15) & (np.abs(centres[:, 1]) < 0.15)
    return int(np.count_nonzero(near))


def test_a_slab_that_is_gone_is_cleared_when_the_plane_behind_it_is_seen_through_it():
    mapper = plane_mapper()
    for _ in range(3):
        mapper.integrate_frame(slab_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    mapper.update_grid()
    assert occupied_cells_near(mapper, SLAB_Z_M) > 0  # fused: it stood there

    cleared = 0
    for _ in range(8):  # the slab has gone: the camera sees the plane through where it stood (each pass's rays
        # fall between the last ones')
        mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
        cleared += clear(mapper, plane_depth(), np.eye(4))
        mapper.carve(plane_depth(), SCALE, CAMERA, np.eye(4))
    mapper.update_grid()
    assert cleared > 0
    assert occupied_cells_near(mapper, SLAB_Z_M) == 0
    assert occupied_cells_near(mapper, PLANE_Z_M) > 0  # the plane is kept


def test_a_surface_that_stays_is_not_cleared_by_rays_that_graze_it():
    """A floor seen at a shallow angle (its rays pass just above it for metres) loses nothing."""
    mapper = plane_mapper()
    eye = np.array([-1.8, 0.0, 0.3])  # 0.3 m above a floor at z = 0, looking 10 degrees down it
    pose = look_at(eye, eye + [np.cos(np.deg2rad(10)), 0.0, -np.sin(np.deg2rad(10))])
    v, u = np.mgrid[0:H, 0:W]
    rays = np.stack([(u - CAMERA[0, 2]) / CAMERA[0, 0], (v - CAMERA[1, 2]) / CAMERA[1, 1], np.ones((H, W))], -1)
    down = -(rays @ pose[:3, :3].T)[..., 2]  # how fast each ray drops, per metre of z-depth
    depth_m = np.where(down > 1e-3, 0.3 / np.maximum(down, 1e-3), 0.0)  # where it meets the floor
    depth = np.where(depth_m < 3.5, depth_m * SCALE, 0).astype(np.uint16)
    assert np.count_nonzero(depth) > 0.3 * depth.size
    for _ in range(3):
        mapper.integrate_frame(depth, SCALE, CAMERA, pose, color_rgb=GREY)
    mapper.update_grid()
    before = int(np.count_nonzero(mapper.grid.states == MapSlices.OCCUPIED))
    cleared = sum(clear(mapper, depth, pose) for _ in range(3))
    mapper.update_grid()
    after = int(np.count_nonzero(mapper.grid.states == MapSlices.OCCUPIED))
    assert before > 100
    assert after >= 0.99 * before, (before, after, cleared)
