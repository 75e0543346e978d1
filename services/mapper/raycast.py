"""Fused depth cast from the TSDF on the CPU, in time that grows with the view, not the map.

Open3D 0.20's `VoxelBlockGrid.ray_cast` on the CPU costs time in proportion to every block the
map holds, whatever blocks it is given: measured here at 2 cm, a 640 x 480 view (a ray per 2 x 2
pixels) took 46 ms in a map of 24 k blocks and 258 ms in one of 411 k (a floor), on the
integration path of every frame. This kernel reads the grid's voxels in place (Open3D
hands its attribute buffers to numpy without a copy) through a dense lookup of the view's own
blocks, and marches each ray: across a block the view does not hold it jumps to the block's far
side (no surface was fused there), through unobserved voxels one voxel at a time, through observed
ones by the truncated distance they hold (at least half a voxel), and stops at the first crossing
from in front of a surface (positive) to behind it (zero or negative), interpolated linearly
between the two samples. Samples are the voxel a point falls in (no trilinear blend), so depth is
good to about half a voxel (tests/unit/test_tsdf.py compares it with Open3D's own cast).
"""

import numpy as np

from liftnav.compiled import numba


def view_lookup(block_keys: np.ndarray, buffer_indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lookup, first block key): a dense int64 array over the blocks' bounding box, holding each
    block's buffer index (-1 where the view has no block)."""
    lo = block_keys.min(axis=0)
    lookup = np.full(tuple(block_keys.max(axis=0) - lo + 1), -1, np.int64)
    local = block_keys - lo
    lookup[local[:, 0], local[:, 1], local[:, 2]] = buffer_indices
    return lookup, lo.astype(np.int64)


@numba.njit(cache=True, parallel=True)
def cast_depth(
    tsdf, weight, lookup, lookup_lo, voxel_m, trunc_m, camera_from_pixel, world_from_camera, shape, stride, near, far
):
    """(rows, cols) float32 z-depth of the first surface along each ray of a stride x stride pixel
    cell's centre (0 where none). tsdf and weight: (capacity, R, R, R) [z, y, x] as Open3D
    keeps them without the channel axis, tsdf in units of trunc_m; camera_from_pixel: K^-1."""
    rows, cols = shape
    res = tsdf.shape[1]
    block_m = voxel_m * res
    out = np.zeros((rows, cols), np.float32)
    k, r, o = camera_from_pixel, world_from_camera, world_from_camera[:3, 3]
    for row in numba.prange(rows):
        v = row * stride + (stride - 1) / 2.0
        for col in range(cols):
            u = col * stride + (stride - 1) / 2.0
            # the ray in the camera frame, scaled to z = 1 (a metre of z-depth), then in the world
            cx, cy, cz = k[0, 0] * u + k[0, 1] * v + k[0, 2], k[1, 0] * u + k[1, 1] * v + k[1, 2], 1.0
            cx, cy = cx / (k[2, 0] * u + k[2, 1] * v + k[2, 2]), cy / (k[2, 0] * u + k[2, 1] * v + k[2, 2])
            dx = r[0, 0] * cx + r[0, 1] * cy + r[0, 2] * cz
            dy = r[1, 0] * cx + r[1, 1] * cy + r[1, 2] * cz
            dz = r[2, 0] * cx + r[2, 1] * cy + r[2, 2] * cz
            t = near
            last_t, last_sdf = 0.0, np.nan
            while t < far:
                px, py, pz = o[0] + t * dx, o[1] + t * dy, o[2] + t * dz
                bx, by, bz = np.floor(px / block_m), np.floor(py / block_m), np.floor(pz / block_m)
                ix, iy, iz = int(bx) - lookup_lo[0], int(by) - lookup_lo[1], int(bz) - lookup_lo[2]
                buffer = -1
                if 0 <= ix < lookup.shape[0] and 0 <= iy < lookup.shape[1] and 0 <= iz < lookup.shape[2]:
                    buffer = lookup[ix, iy, iz]
                if buffer < 0:  # to the far side of this block
                    exit_t = min(_exit(px, dx, bx, block_m), _exit(py, dy, by, block_m), _exit(pz, dz, bz, block_m))
                    last_sdf = np.nan
                    t += max(exit_t, 1e-4) + 1e-5
                    continue
                x = min(max(int((px - bx * block_m) / voxel_m), 0), res - 1)
                y = min(max(int((py - by * block_m) / voxel_m), 0), res - 1)
                z = min(max(int((pz - bz * block_m) / voxel_m), 0), res - 1)
                if weight[buffer, z, y, x] <= 0:
                    last_sdf = np.nan
                    t += voxel_m
                    continue
                sdf = tsdf[buffer, z, y, x]
                if last_sdf > 0 and sdf <= 0:
                    out[row, col] = last_t + last_sdf / (last_sdf - sdf) * (t - last_t)
                    break
                last_t, last_sdf = t, sdf
                t += max(sdf * trunc_m, 0.5 * voxel_m) if sdf > 0 else voxel_m
    return out


@numba.njit(cache=True, inline="always")
def _exit(p, d, b, block_m):
    """The ray length (per unit of d) from p to where it leaves block b along one axis."""
    if d > 1e-12:
        return ((b + 1) * block_m - p) / d
    if d < -1e-12:
        return (b * block_m - p) / d
    return np.inf


def warm_up() -> None:
    """Compiles (or loads from numba's cache) the kernel before the first frame needs it."""
    voxels = np.zeros((1, 2, 2, 2), np.float32)
    lookup, lo = view_lookup(np.zeros((1, 3), np.int64), np.zeros(1, np.int64))
    cast_depth(voxels, voxels, lookup, lo, 0.1, 0.4, np.eye(3), np.eye(4), (2, 2), 1, 0.1, 1.0)
