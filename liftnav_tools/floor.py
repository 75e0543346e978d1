"""The floor of a recording, found in its first frames, and the up direction it gives.

A prior comes from the cameras: a hand-held or robot-mounted camera is held roughly upright,
so the mean of its up vectors (-y of an OpenCV camera) points roughly up. The frames' depth is
back-projected into the world, and the largest planes are found with RANSAC (Open3D's
segment_plane); the floor is the largest whose normal, turned toward the cameras, lies within
MAX_TILT_FROM_PRIOR_DEG of the prior and that has the cameras above it. Its normal is up. An
up direction within SNAP_DEG of a world axis is snapped onto it, so an axis-aligned recording
is rotated exactly. No floor: the prior is used, and the estimate says so.
"""

import logging
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from liftnav.geometry import backproject, transform_points
from liftnav.images import decode_uint16_png
from liftnav_tools.gravity import UP_AXES

log = logging.getLogger(__name__)

FRAMES_LOOKED_AT = 60
FRAMES_SAMPLED = 12
PIXEL_STRIDE = 8
RANSAC_DISTANCE_M = 0.03
PLANES_TRIED = 5
MAX_TILT_FROM_PRIOR_DEG = 35.0
SNAP_DEG = 5.0
MIN_FLOOR_POINTS = 200
RANSAC_SEED = 0  # the same recording gives the same floor, the same map and the same object positions


@dataclass
class UpEstimate:
    up_world: np.ndarray  # (3,) unit vector, the recording's world frame
    how: str  # a sentence: which plane or prior, snapped or not

    def axis_name(self) -> str | None:
        for name, axis in UP_AXES.items():
            if np.allclose(self.up_world, axis):
                return name
        return None


def _points_and_cameras(frames) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(world points (N, 3), camera centres (F, 3), camera up vectors (F, 3))."""
    points, centres, ups = [], [], []
    for frame in frames:
        world_from_camera = np.asarray(frame.world_from_camera, float)
        centres.append(world_from_camera[:3, 3])
        ups.append(-world_from_camera[:3, 1])
        depth_m = decode_uint16_png(frame.depth_png)[::PIXEL_STRIDE, ::PIXEL_STRIDE] / frame.depth_scale_per_m
        v, u = np.nonzero(depth_m > 0)
        if not len(v):
            continue
        camera_points = backproject(u * PIXEL_STRIDE, v * PIXEL_STRIDE, depth_m[v, u], frame.intrinsics.matrix())
        points.append(transform_points(world_from_camera, camera_points))
    return (np.concatenate(points) if points else np.zeros((0, 3))), np.array(centres), np.array(ups)


def _snapped(up: np.ndarray) -> tuple[np.ndarray, str]:
    best = max(UP_AXES, key=lambda name: float(np.dot(up, UP_AXES[name])))
    angle = float(np.degrees(np.arccos(np.clip(np.dot(up, UP_AXES[best]), -1.0, 1.0))))
    if angle <= SNAP_DEG:
        return np.asarray(UP_AXES[best], float), f"snapped to the world's {best} axis ({angle:.1f} deg off it)"
    return up, f"{angle:.1f} deg from the nearest axis ({best}), so not snapped"


def _least_squares_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    """(unit normal, offset) of the plane n . p + offset = 0 through points (N, 3) by least squares:
    RANSAC's plane rests on the three points it drew, the fit on all its inliers."""
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][-1]
    return normal, -float(normal @ centre)


def estimate_up(dataset) -> UpEstimate:
    """Up from the first FRAMES_LOOKED_AT frames of a dataset (see the module's docstring)."""
    count = min(len(dataset), FRAMES_LOOKED_AT)
    if count == 0:
        raise ValueError("the dataset has no frames to find the floor in")
    picks = np.unique(np.linspace(0, count - 1, min(count, FRAMES_SAMPLED)).round().astype(int))
    points, centres, ups = _points_and_cameras(dataset[int(i)] for i in picks)
    prior = ups.mean(axis=0)
    prior /= np.linalg.norm(prior)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    o3d.utility.random.seed(RANSAC_SEED)
    best, best_count = None, 0
    for _ in range(PLANES_TRIED):
        if len(cloud.points) < MIN_FLOOR_POINTS:
            break
        _, inliers = cloud.segment_plane(RANSAC_DISTANCE_M, 3, 200)
        normal, offset = _least_squares_plane(np.asarray(cloud.points)[inliers])
        heights = centres @ normal + offset  # signed, camera centres above the plane > 0
        if np.median(heights) < 0:
            normal, heights = -normal, -heights
        tilt = float(np.degrees(np.arccos(np.clip(normal @ prior, -1.0, 1.0))))
        if tilt <= MAX_TILT_FROM_PRIOR_DEG and np.mean(heights > 0.1) > 0.9 and len(inliers) > best_count:
            best, best_count = normal, len(inliers)
        cloud = cloud.select_by_index(inliers, invert=True)
    if best is None:
        up, snap = _snapped(prior)
        return UpEstimate(
            up,
            f"no floor under the cameras in the first {count} frames: up is the cameras' mean up vector, {snap}",
        )
    up, snap = _snapped(best)
    return UpEstimate(up, f"the floor ({best_count} points in {len(picks)} of the first {count} frames), {snap}")
