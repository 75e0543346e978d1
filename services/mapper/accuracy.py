"""How well a TSDF map matches a world's ground-truth mesh: the error of its signed distances
near the surface, and how much of the true surface it covers."""

import numpy as np
import open3d as o3d
import open3d.core as o3c
from scipy.spatial import cKDTree

from services.mapper.tsdf import TsdfMap


def observed_voxels(tsdf: TsdfMap) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) and sdf_m (N,) of every observed voxel."""
    keys, sdf_m, weight = tsdf.block_voxels(tsdf.all_block_keys())
    r = tsdf.params.block_resolution
    local = np.indices((r, r, r)).transpose(1, 2, 3, 0)[..., ::-1]  # [z, y, x] -> (x, y, z)
    points = (keys[:, None, None, None, :] * r + local) * tsdf.params.voxel_size_m
    observed = weight > 0
    return points[observed].reshape(-1, 3), sdf_m[observed]


def tsdf_errors_m(
    tsdf: TsdfMap, mesh: o3d.geometry.TriangleMesh, *, band_m: float, max_samples: int = 400_000, seed: int = 0
) -> np.ndarray:
    """|TSDF - true signed distance| at observed voxels whose TSDF lies within band_m of the surface."""
    points, sdf_m = observed_voxels(tsdf)
    near = np.abs(sdf_m) < band_m
    points, sdf_m = points[near], sdf_m[near]
    if len(points) > max_samples:
        pick = np.random.default_rng(seed).choice(len(points), max_samples, replace=False)
        points, sdf_m = points[pick], sdf_m[pick]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    true_m = scene.compute_signed_distance(o3c.Tensor(points.astype(np.float32))).numpy()
    return np.abs(sdf_m - true_m)


def surface_coverage(
    tsdf: TsdfMap,
    mesh: o3d.geometry.TriangleMesh,
    *,
    tolerance_m: float,
    region_min_m=None,
    region_max_m=None,
    n_samples: int = 200_000,
) -> float:
    """Fraction of points sampled uniformly on the true surface (within the region, e.g. the
    room's inside, so the walls' outer faces do not count) with a mapped surface voxel
    (observed, |sdf| below one voxel) within tolerance_m."""
    points, sdf_m = observed_voxels(tsdf)
    surface = points[np.abs(sdf_m) < tsdf.params.voxel_size_m]
    if len(surface) == 0:
        return 0.0
    o3d.utility.random.seed(0)
    samples = np.asarray(mesh.sample_points_uniformly(n_samples).points)
    if region_min_m is not None:
        samples = samples[np.all((samples >= region_min_m) & (samples <= region_max_m), axis=1)]
    distance, _ = cKDTree(surface).query(samples, distance_upper_bound=tolerance_m)
    return float(np.mean(np.isfinite(distance)))
