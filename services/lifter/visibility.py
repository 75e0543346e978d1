"""Negative evidence: which objects a frame should have shown.

An object should have been seen when its box's centre projects inside the image (away from the
border, where a detector cuts objects off), it is near enough to appear at least `min_size_px`
across, and the fused depth there does not stop in front of it (it is not occluded). A frame with
no fused depth at that pixel says nothing either way. The caller compares what should have been
seen with what was detected."""

from dataclasses import dataclass

import numpy as np

from liftnav.geometry import invert_rigid, transform_points
from services.lifter.lifting import CameraView


@dataclass(frozen=True)
class VisibilityParams:
    border_fraction: float = 0.08  # of the image's width and height, each side
    min_size_px: float = 24.0  # the box's mean side as it appears, in the frame's pixels
    occlusion_margin_m: float = 0.15  # beyond half the box's diagonal
    window_px: int = 2  # the depth test reads the (2w+1)^2 pixels around the centre


def should_see(
    aabb_min_world_m: np.ndarray, aabb_max_world_m: np.ndarray, view: CameraView, params: VisibilityParams
) -> np.ndarray:
    """(N,) bool: for N boxes (N, 3 corners), whether the view shows each one unoccluded."""
    aabb_min_world_m, aabb_max_world_m = np.atleast_2d(aabb_min_world_m), np.atleast_2d(aabb_max_world_m)
    if len(aabb_min_world_m) == 0:
        return np.zeros(0, bool)
    height, width = view.depth_m.shape
    centres_camera = transform_points(invert_rigid(view.world_from_camera), (aabb_min_world_m + aabb_max_world_m) / 2)
    z = centres_camera[:, 2]
    seen = z > 0.1
    safe_z = np.where(seen, z, 1.0)
    uv = centres_camera[:, :2] @ view.camera_matrix[:2, :2].T / safe_z[:, None] + view.camera_matrix[:2, 2]
    border_u, border_v = params.border_fraction * width, params.border_fraction * height
    seen &= (uv[:, 0] >= border_u) & (uv[:, 0] < width - border_u)
    seen &= (uv[:, 1] >= border_v) & (uv[:, 1] < height - border_v)
    sides = aabb_max_world_m - aabb_min_world_m
    seen &= sides.mean(axis=1) * view.camera_matrix[0, 0] * view.pixel_scale / safe_z >= params.min_size_px
    half_diagonal = np.linalg.norm(sides, axis=1) / 2
    for i in np.flatnonzero(seen):
        u, v, w = int(uv[i, 0]), int(uv[i, 1]), params.window_px
        window = view.depth_m[max(v - w, 0) : v + w + 1, max(u - w, 0) : u + w + 1]
        valid = window[window > 0]
        # Unknown depth says nothing; a surface well in front of the box hides it.
        seen[i] = len(valid) > 0 and np.median(valid) >= z[i] - half_diagonal[i] - params.occlusion_margin_m
    return seen
