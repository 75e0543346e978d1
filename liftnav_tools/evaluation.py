"""Judging trajectories against ground truth (docs/architecture.md "Evaluation"): clearance from the GT
mesh along the trajectory sampled every <= 1 cm, path length."""

import numpy as np
import open3d as o3d
import open3d.core as o3c

from liftnav.polyline import resample


class SurfaceDistance:
    """Unsigned distance to a triangle mesh (N, 3) -> (N,), metres."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray) -> None:
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(
            o3c.Tensor(np.asarray(vertices, np.float32)), o3c.Tensor(np.asarray(triangles, np.uint32))
        )

    @classmethod
    def from_ply(cls, path) -> "SurfaceDistance":
        mesh = o3d.io.read_triangle_mesh(str(path))
        if len(mesh.triangles) == 0:
            raise ValueError(f"{path} holds no triangles")
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.triangles))

    def __call__(self, points_world: np.ndarray) -> np.ndarray:
        return self._scene.compute_distance(o3c.Tensor(np.asarray(points_world, np.float32))).numpy()


def min_clearance_m(points: np.ndarray, distance: SurfaceDistance) -> float:
    return float(distance(resample(points, 0.01)).min())


def rest_to_rest_bound_s(length_m: float, *, v_max_mps: float, a_max_mps2: float) -> float:
    """The least time to travel length_m in a straight line from rest to rest."""
    if length_m <= v_max_mps**2 / a_max_mps2:  # too short to reach v_max: accelerate half, brake half
        return 2.0 * float(np.sqrt(length_m / a_max_mps2))
    return length_m / v_max_mps + v_max_mps / a_max_mps2
