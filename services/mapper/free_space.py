"""Free space seen along depth rays. A TSDF allocates blocks only near surfaces, so the space a
camera looked through (the room's open middle) needs carving to be known free for planning."""

import numpy as np


def _ray_samples(
    depth_m, camera_matrix, world_from_camera, *, stride_px: int, step_m: float, stop_short_m: float, offset_px=(0, 0)
):
    """(directions (N, 3) per metre of z-depth, steps (S,) z-depths, keep (N, S)): every
    stride_px-th pixel's ray (from offset_px, (u, v)), sampled every step_m from the camera up to
    stop_short_m before its measured surface; None when no pixel reaches that far."""
    v, u = np.mgrid[offset_px[1] : depth_m.shape[0] : stride_px, offset_px[0] : depth_m.shape[1] : stride_px]
    depth = depth_m[v, u].reshape(-1)
    valid = depth > stop_short_m
    u, v, depth = u.reshape(-1)[valid], v.reshape(-1)[valid], depth[valid]
    if len(depth) == 0:
        return None
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    directions_camera = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(depth)], axis=-1)  # z = 1
    directions = (directions_camera @ world_from_camera[:3, :3].T).astype(np.float32)
    steps = (np.arange(int(np.ceil(depth.max() / step_m))) * step_m).astype(np.float32)
    keep = steps[None, :] < (depth - stop_short_m)[:, None].astype(np.float32)
    return directions, steps, keep


def free_cells(
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    world_from_camera: np.ndarray,
    *,
    origin_m: np.ndarray,
    shape: tuple[int, int, int],
    cell_size_m: float,
    stride_px: int,
    step_m: float,
    stop_short_m: float,
) -> np.ndarray:
    """Flat indices (into a grid of `shape` cells from origin_m) of the cells crossed by the rays of
    every stride_px-th pixel, sampled every step_m of z-depth from the camera up to stop_short_m
    before the measured surface. Duplicates are left in (setting them twice is cheaper than unique)."""
    samples = _ray_samples(depth_m, camera_matrix, world_from_camera, stride_px=stride_px, step_m=step_m,
                           stop_short_m=stop_short_m)  # fmt: skip
    if samples is None:
        return np.zeros(0, np.int64)
    directions, steps, keep = samples
    flat = np.zeros(keep.shape, np.int64)
    inv_cell = np.float32(1.0 / cell_size_m)
    for axis in range(3):
        start = np.float32((world_from_camera[axis, 3] - origin_m[axis]) * inv_cell)
        cell = np.floor(start + steps[None, :] * (directions[:, axis, None] * inv_cell)).astype(np.int64)
        keep &= (cell >= 0) & (cell < shape[axis])
        flat = flat * shape[axis] + cell
    return flat[keep]


def free_points(
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    world_from_camera: np.ndarray,
    *,
    stride_px: int,
    step_m: float,
    stop_short_m: float,
    offset_px: tuple[int, int] = (0, 0),
) -> np.ndarray:
    """(M, 3) world points the same rays crossed, up to stop_short_m before their surfaces: space
    the camera saw through."""
    samples = _ray_samples(depth_m, camera_matrix, world_from_camera, stride_px=stride_px, step_m=step_m,
                           stop_short_m=stop_short_m, offset_px=offset_px)  # fmt: skip
    if samples is None:
        return np.zeros((0, 3), np.float32)
    directions, steps, keep = samples
    ray, step = np.nonzero(keep)
    origin = np.asarray(world_from_camera[:3, 3], np.float32)
    return origin + steps[step, None] * directions[ray]
