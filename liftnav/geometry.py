"""Rigid transforms and pinhole (back-)projection. Camera frames use the OpenCV convention."""

import numpy as np


def invert_rigid(a_from_b: np.ndarray) -> np.ndarray:
    """b_from_a for a 4x4 rigid transform a_from_b."""
    rotation, translation = a_from_b[:3, :3], a_from_b[:3, 3]
    b_from_a = np.eye(4)
    b_from_a[:3, :3] = rotation.T
    b_from_a[:3, 3] = -rotation.T @ translation
    return b_from_a


def transform_points(a_from_b: np.ndarray, points_b: np.ndarray) -> np.ndarray:
    """points_b: (N, 3) -> points_a: (N, 3)."""
    return points_b @ a_from_b[:3, :3].T + a_from_b[:3, 3]


def backproject(u_px: np.ndarray, v_px: np.ndarray, depth_m: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Pixels with z-depth to camera-frame points, D(u, v) K^-1 [u v 1]^T: (N, 3) metres."""
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    x = (np.asarray(u_px, np.float64) - cx) / fx * depth_m
    y = (np.asarray(v_px, np.float64) - cy) / fy * depth_m
    return np.stack([x, y, np.asarray(depth_m, np.float64)], axis=-1)


def project(points_camera: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) with z > 0 to pixel coordinates (N, 2)."""
    z = points_camera[:, 2]
    if np.any(z <= 0):
        raise ValueError("points behind the camera cannot be projected")
    uvw = points_camera @ camera_matrix.T
    return uvw[:, :2] / z[:, None]


def look_at(eye_world: np.ndarray, target_world: np.ndarray, up_world=(0.0, 0.0, 1.0)) -> np.ndarray:
    """world_from_camera of an OpenCV camera at eye looking at target (z forward, y down)."""
    eye_world = np.asarray(eye_world, np.float64)
    forward = np.asarray(target_world, np.float64) - eye_world
    norm = np.linalg.norm(forward)
    if norm < 1e-9:
        raise ValueError("eye and target coincide")
    forward /= norm
    right = np.cross(forward, np.asarray(up_world, np.float64))
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("viewing direction is parallel to up")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    world_from_camera = np.eye(4)
    world_from_camera[:3, 0], world_from_camera[:3, 1], world_from_camera[:3, 2] = right, down, forward
    world_from_camera[:3, 3] = eye_world
    return world_from_camera


def point_to_aabb_distance(points: np.ndarray, aabb_min: np.ndarray, aabb_max: np.ndarray) -> np.ndarray:
    """Euclidean distance of points (N, 3) to an axis-aligned box (0 inside)."""
    gap = np.maximum(np.maximum(aabb_min - points, points - aabb_max), 0.0)
    return np.linalg.norm(gap, axis=-1)
