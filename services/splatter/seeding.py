"""New Gaussians where the splat is still thin in a keyframe: one per SEED_STRIDE_PX block whose
pixels the current splat covers with less than COVERED_ALPHA, at the frame's depth, coloured by
the frame, sized by the block's footprint at that depth (GSFusion sizes its seeds by quadtree
leaf; a fixed block is the simple case of it), nearly opaque, round."""

import numpy as np
import torch

from services.splatter.gaussians import SH_C0, Gaussians

SEED_STRIDE_PX = 4
COVERED_ALPHA = 0.5
SEED_OPACITY = 0.7
MAX_DEPTH_M = 6.0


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
    fx, fy, cx, cy = camera_matrix[0, 0], camera_matrix[1, 1], camera_matrix[0, 2], camera_matrix[1, 2]
    camera_points = np.column_stack([(u + 0.5 - cx) * z / fx, (v + 0.5 - cy) * z / fy, z])
    world = camera_points @ world_from_camera[:3, :3].T + world_from_camera[:3, 3]
    scale = np.maximum(z * s / (2 * fx), 1e-3)
    colour = rgb[v, u].astype(np.float32) / 255.0
    n = len(z)

    def t(values):
        return torch.tensor(np.asarray(values, np.float32), device=device)

    return Gaussians(
        means=t(world),
        log_scales=t(np.repeat(np.log(scale)[:, None], 3, axis=1)),
        quaternions=t(np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))),
        opacity_logits=t(np.full(n, np.log(SEED_OPACITY / (1 - SEED_OPACITY)))),
        sh_dc=t((colour - 0.5) / SH_C0),
    )


def concatenated(a: Gaussians, b: Gaussians) -> Gaussians:
    return Gaussians(*(torch.cat([x.detach(), y.detach()]) for x, y in zip(a.parameters(), b.parameters())))
