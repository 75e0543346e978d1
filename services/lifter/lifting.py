"""Lifting one 2D detection into 3D (paper III-A): back-project its pixels with the fused depth,
p_W = T_WB (D(u, v) K^-1 [u v 1]^T), and take the median as the detection's point."""

from dataclasses import dataclass

import numpy as np

from liftnav.geometry import backproject, transform_points


@dataclass(frozen=True)
class Observation:
    label: str
    score: float
    point_world_m: np.ndarray  # (3,) median of the back-projected pixels
    aabb_min_world_m: np.ndarray  # (3,) 5th percentile per axis
    aabb_max_world_m: np.ndarray  # (3,) 95th percentile per axis
    stamp_ns: int


def lift_pixels(
    mask: np.ndarray,
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    world_from_camera: np.ndarray,
    *,
    min_pixels: int = 10,
):
    """(point, aabb_min, aabb_max) in the world frame of the mask's pixels with depth, or None."""
    v, u = np.nonzero(mask & (depth_m > 0))
    if len(u) < min_pixels:
        return None
    depth = depth_m[v, u]
    # Mask pixels that see past the object (between a chair's legs, over an edge) lie far behind
    # it: keep depths within 3 robust standard deviations (MAD) of the median, plus 10 cm.
    median = np.median(depth)
    keep = np.abs(depth - median) <= 3 * 1.4826 * np.median(np.abs(depth - median)) + 0.1
    u, v, depth = u[keep], v[keep], depth[keep]
    points_world = transform_points(world_from_camera, backproject(u, v, depth, camera_matrix))
    low, median, high = np.percentile(points_world, [5, 50, 95], axis=0)
    return median, low, high
