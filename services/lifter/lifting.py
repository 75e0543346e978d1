"""Lifting 2D detections into 3D (paper III-A): back-project a detection's pixels with the fused
depth, p_W = T_WB (D(u, v) K^-1 [u v 1]^T), and take the median as the detection's point."""

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from liftnav.geometry import backproject, transform_points


@dataclass(frozen=True)
class CameraView:
    """What the lifter knows of one frame: when it was taken, the fused depth (metres, 0 = none),
    the pinhole matrix and the camera's pose. A downsampled view keeps every `pixel_scale`-th
    pixel (its matrix scaled to match)."""

    stamp_ns: int
    depth_m: np.ndarray  # (H, W)
    camera_matrix: np.ndarray  # (3, 3)
    world_from_camera: np.ndarray  # (4, 4)
    pixel_scale: int = 1  # pixels of the frame per pixel of depth_m

    @property
    def position_world_m(self) -> np.ndarray:
        return np.asarray(self.world_from_camera, float)[:3, 3]

    def downsampled(self, max_width_px: int) -> "CameraView":
        """The same view with at most max_width_px columns (what is kept of past frames)."""
        step = max(1, -(-self.depth_m.shape[1] // max_width_px))
        if step == 1:
            return self
        camera_matrix = np.asarray(self.camera_matrix, float).copy()
        camera_matrix[:2] /= step
        return CameraView(
            self.stamp_ns,
            np.ascontiguousarray(self.depth_m[::step, ::step]),
            camera_matrix,
            np.asarray(self.world_from_camera, float),
            self.pixel_scale * step,
        )


@dataclass(frozen=True)
class Observation:
    label: str
    score: float
    point_world_m: np.ndarray  # (3,) median of the back-projected pixels
    aabb_min_world_m: np.ndarray  # (3,) 5th percentile per axis
    aabb_max_world_m: np.ndarray  # (3,) 95th percentile per axis
    stamp_ns: int
    camera_world_m: np.ndarray | None  # (3,) where the camera was; None: not known (stored before it was)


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


def lift_detections(
    detections: Iterable[tuple[str, float, np.ndarray]], view: CameraView, *, min_pixels: int = 10
) -> list[Observation]:
    """A frame's detections (label, score, full-image mask) as observations; those without enough
    pixels with depth are left out."""
    observations = []
    for label, score, mask in detections:
        lifted = lift_pixels(mask, view.depth_m, view.camera_matrix, view.world_from_camera, min_pixels=min_pixels)
        if lifted is not None:
            observations.append(Observation(label, score, *lifted, view.stamp_ns, view.position_world_m))
    return observations
