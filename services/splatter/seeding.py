"""New Gaussians where the splat is still thin in a keyframe: one per SEED_STRIDE_PX block whose
pixels the current splat covers with less than COVERED_ALPHA, at the frame's depth, coloured by
the frame, sized by the block's footprint at that depth (GSFusion sizes its seeds by quadtree
leaf; a fixed block is the simple case of it), nearly opaque, and flat: a disc in the surface
(normal from the depth image), so a floor seen at a grazing angle is not smeared by round blobs."""

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from services.splatter.gaussians import SH_C0, Gaussians

SEED_STRIDE_PX = 4
COVERED_ALPHA = 0.5
SEED_OPACITY = 0.9  # (measured: 0.7 -> 0.9 gave +0.6 dB held-out on the textured demo)
SEED_SIZE = 0.6  # sigma as a share of the block footprint: neighbours overlap, no gaps (measured)
MAX_DEPTH_M = 6.0
THICKNESS = 0.1  # a seed's extent along its normal, as a share of its radius
MAX_STRETCH = 4.0  # at most this much longer along the tilt (grazing views)
EDGE_RATIO = 0.05  # a neighbour this much nearer or farther (of the depth) lies across an edge


def _camera_points(depth_m: np.ndarray, camera_matrix: np.ndarray) -> np.ndarray:
    """(H, W, 3) back-projected points, camera frame (OpenCV pixel centres)."""
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    v, u = np.mgrid[: depth_m.shape[0], : depth_m.shape[1]]
    return np.stack([(u - cx) * depth_m / fx, (v - cy) * depth_m / fy, depth_m], -1)


def surface_normals(points: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals at pixels (v, u) from the neighbouring points (central differences),
    turned toward the camera; where a neighbour lies across a depth edge, the direction to the
    camera instead (a seed there is round in effect: it faces its view)."""
    h, w, _ = points.shape
    up, down = points[np.maximum(v - 1, 0), u], points[np.minimum(v + 1, h - 1), u]
    left, right = points[v, np.maximum(u - 1, 0)], points[v, np.minimum(u + 1, w - 1)]
    normals = np.cross(down - up, right - left)
    centre = points[v, u]
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    facing = -centre / np.linalg.norm(centre, axis=1, keepdims=True)
    normals = np.where(length > 1e-12, normals / np.maximum(length, 1e-12), facing)
    normals = np.where(np.sum(normals * centre, axis=1, keepdims=True) > 0, -normals, normals)
    z = centre[:, 2:]
    across_edge = np.maximum.reduce([np.abs(p[:, 2:] - z) for p in (up, down, left, right)]) > EDGE_RATIO * z
    return np.where(across_edge, facing, normals)


def seed(rgb: np.ndarray, depth_m: np.ndarray, camera_matrix: np.ndarray, world_from_camera: np.ndarray,
         covered_alpha: np.ndarray | None, device: str = "cpu") -> Gaussians:  # fmt: skip
    """rgb (H, W, 3) uint8, depth_m (H, W), covered_alpha (H, W) of the current splat or None."""
    s = SEED_STRIDE_PX
    v, u = np.mgrid[s // 2 : depth_m.shape[0] : s, s // 2 : depth_m.shape[1] : s]
    v, u = v.reshape(-1), u.reshape(-1)
    z = depth_m[v, u]
    keep = (z > 0.1) & (z < MAX_DEPTH_M)
    if covered_alpha is not None:
        keep &= covered_alpha[v, u] < COVERED_ALPHA
    v, u, z = v[keep], u[keep], z[keep]
    points = _camera_points(depth_m, camera_matrix)
    centre = points[v, u]
    normal = surface_normals(points, v, u)
    # a flat disc in the surface: across the block's footprint on it (longer along the direction
    # the surface tilts away from the camera: the block's footprint there is 1 / cos longer)
    view = -centre / np.linalg.norm(centre, axis=1, keepdims=True)
    cos = np.clip(np.abs(np.sum(view * normal, axis=1)), 1.0 / MAX_STRETCH, 1.0)
    tilt = view - np.sum(view * normal, axis=1, keepdims=True) * normal
    tilt_length = np.linalg.norm(tilt, axis=1, keepdims=True)
    fallback = np.cross(normal, [1.0, 0.0, 0.0])  # a frontal disc: any in-plane axis
    fallback = np.where(np.linalg.norm(fallback, axis=1, keepdims=True) < 1e-6, np.cross(normal, [0.0, 1.0, 0.0]),
                        fallback)  # fmt: skip
    tilt = np.where(tilt_length > 1e-6, tilt / np.maximum(tilt_length, 1e-12), fallback)
    tilt /= np.linalg.norm(tilt, axis=1, keepdims=True)
    across = np.cross(normal, tilt)
    in_camera = np.stack([tilt, across, normal], -1)  # (N, 3, 3): columns are the disc's axes
    in_world = world_from_camera[:3, :3] @ in_camera
    radius = np.maximum(z * s / camera_matrix[0, 0] * SEED_SIZE, 1e-3)
    scales = np.column_stack([radius / cos, radius, radius * THICKNESS])
    world = centre @ world_from_camera[:3, :3].T + world_from_camera[:3, 3]
    quaternions = Rotation.from_matrix(in_world * np.sign(np.linalg.det(in_world))[:, None, None]).as_quat()
    colour = rgb[v, u].astype(np.float32) / 255.0
    n = len(z)

    def t(values):
        return torch.tensor(np.asarray(values, np.float32), device=device)

    return Gaussians(
        means=t(world),
        log_scales=t(np.log(scales)),
        quaternions=t(quaternions[:, [3, 0, 1, 2]]),  # scipy: x, y, z, w; ours: w, x, y, z
        opacity_logits=t(np.full(n, np.log(SEED_OPACITY / (1 - SEED_OPACITY)))),
        sh_dc=t((colour - 0.5) / SH_C0),
    )


def concatenated(a: Gaussians, b: Gaussians) -> Gaussians:
    return Gaussians(*(torch.cat([x.detach(), y.detach()]) for x, y in zip(a.parameters(), b.parameters())))
