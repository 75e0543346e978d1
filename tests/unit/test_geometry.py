import numpy as np
import pytest

from liftnav.geometry import backproject, invert_rigid, look_at, point_to_aabb_distance, project, transform_points
from liftnav.messages import CameraIntrinsics


def random_pose(rng) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = q, rng.normal(size=3)
    return pose


def test_invert_rigid_round_trip():
    rng = np.random.default_rng(0)
    pose = random_pose(rng)
    np.testing.assert_allclose(invert_rigid(pose) @ pose, np.eye(4), atol=1e-12)
    points = rng.normal(size=(10, 3))
    np.testing.assert_allclose(transform_points(invert_rigid(pose), transform_points(pose, points)), points, atol=1e-12)


def test_backproject_then_project_returns_the_pixels():
    camera = CameraIntrinsics(width_px=320, height_px=240, fx_px=210.0, fy_px=205.0, cx_px=159.5, cy_px=119.5).matrix()
    rng = np.random.default_rng(1)
    u, v = rng.uniform(0, 320, 50), rng.uniform(0, 240, 50)
    depth = rng.uniform(0.3, 6.0, 50)
    points = backproject(u, v, depth, camera)
    np.testing.assert_allclose(points[:, 2], depth)
    np.testing.assert_allclose(project(points, camera), np.stack([u, v], axis=1), atol=1e-9)


def test_world_round_trip_through_a_camera_pose():
    camera = CameraIntrinsics(width_px=640, height_px=480, fx_px=500.0, fy_px=500.0, cx_px=319.5, cy_px=239.5).matrix()
    world_from_camera = look_at([1.0, 2.0, 1.5], [3.0, 4.0, 1.0])
    points_world = np.array([[3.0, 4.0, 1.0], [2.5, 3.0, 0.8], [4.0, 3.5, 1.7]])
    points_camera = transform_points(invert_rigid(world_from_camera), points_world)
    uv = project(points_camera, camera)
    lifted = transform_points(world_from_camera, backproject(uv[:, 0], uv[:, 1], points_camera[:, 2], camera))
    np.testing.assert_allclose(lifted, points_world, atol=1e-9)


def test_look_at_points_the_optical_axis_at_the_target():
    world_from_camera = look_at([0, 0, 1], [2, 0, 1])
    np.testing.assert_allclose(world_from_camera[:3, 2], [1, 0, 0], atol=1e-12)  # z forward
    np.testing.assert_allclose(world_from_camera[:3, 1], [0, 0, -1], atol=1e-12)  # y down
    np.testing.assert_allclose(world_from_camera[:3, :3] @ world_from_camera[:3, :3].T, np.eye(3), atol=1e-12)
    with pytest.raises(ValueError):
        look_at([0, 0, 0], [0, 0, 0])


def test_project_rejects_points_behind_the_camera():
    with pytest.raises(ValueError):
        project(np.array([[0.0, 0.0, -1.0]]), np.eye(3))


def test_point_to_aabb_distance():
    lo, hi = np.zeros(3), np.ones(3)
    d = point_to_aabb_distance(np.array([[0.5, 0.5, 0.5], [2.0, 0.5, 0.5], [2.0, 2.0, 0.5]]), lo, hi)
    np.testing.assert_allclose(d, [0.0, 1.0, np.sqrt(2)])
