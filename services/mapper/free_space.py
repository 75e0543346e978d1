"""Free space seen along depth rays. A TSDF allocates blocks only near surfaces, so the space a
camera looked through (the room's open middle) needs carving to be known free for planning."""

import numpy as np

from liftnav.geometry import transform_points


def free_space_samples(
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    world_from_camera: np.ndarray,
    *,
    stride_px: int,
    step_m: float,
    stop_short_m: float,
) -> np.ndarray:
    """World points (M, 3) every step_m (of z-depth) along rays of every stride_px-th pixel,
    from the camera up to stop_short_m before the measured surface."""
    v, u = np.mgrid[0 : depth_m.shape[0] : stride_px, 0 : depth_m.shape[1] : stride_px]
    depth = depth_m[v, u].reshape(-1)
    valid = depth > stop_short_m
    u, v, depth = u.reshape(-1)[valid], v.reshape(-1)[valid], depth[valid]
    if len(depth) == 0:
        return np.zeros((0, 3))
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    directions = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(depth)], axis=-1).astype(np.float32)  # z = 1
    steps = (np.arange(int(np.ceil(depth.max() / step_m))) * step_m).astype(np.float32)
    keep = steps[None, :] < (depth - stop_short_m)[:, None]
    ray_index, step_index = np.nonzero(keep)
    points_camera = directions[ray_index] * steps[step_index, None]
    return transform_points(world_from_camera.astype(np.float32), points_camera)
