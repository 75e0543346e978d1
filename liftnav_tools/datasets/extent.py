"""The world-frame box a dataset's depth reaches: the mapper's bounds for a recording nobody
measured (`liftnav up --dataset`), so a floor larger than the default bounds is not cut.

Every k-th frame (at most MAX_FRAMES of them) is back-projected at every STRIDE_PX-th pixel,
depths beyond depth_max_m (the mapper's own range) left out as the mapper leaves them; the box
of those points and of the camera positions, MARGIN_M wider on every side.
"""

from collections.abc import Sequence

import numpy as np

from liftnav.geometry import backproject, transform_points
from liftnav.images import decode_uint16_png

MAX_FRAMES = 200
STRIDE_PX = 8
MARGIN_M = 0.4


def depth_extent_m(frames: Sequence, depth_max_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) world-frame corners, metres; ValueError for a dataset with no frame."""
    if len(frames) == 0:
        raise ValueError("the dataset has no frames: its extent is unknown")
    step = max(1, len(frames) // MAX_FRAMES)
    low, high = np.full(3, np.inf), np.full(3, -np.inf)
    for i in range(0, len(frames), step):
        frame = frames[i]
        depth_m = decode_uint16_png(frame.depth_png)[::STRIDE_PX, ::STRIDE_PX] / frame.depth_scale_per_m
        v_px, u_px = np.nonzero((depth_m > 0) & (depth_m <= depth_max_m))
        points = backproject(u_px * STRIDE_PX, v_px * STRIDE_PX, depth_m[v_px, u_px], frame.intrinsics.matrix())
        points = np.vstack([transform_points(frame.world_from_camera, points), frame.world_from_camera[None, :3, 3]])
        low, high = np.minimum(low, points.min(axis=0)), np.maximum(high, points.max(axis=0))
    return low - MARGIN_M, high + MARGIN_M
