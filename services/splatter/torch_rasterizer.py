"""A tiled Gaussian-splat rasterizer in plain PyTorch: forward, and backward through autograd, on
CPU or CUDA (the `torch` backend; gsplat is the CUDA one).

The 3DGS forward model (Kerbl et al. 2023): each Gaussian's covariance is projected with the
pinhole's Jacobian (EWA splatting) and dilated by DILATION_PX2; it covers the 16 x 16 px tiles its
3-sigma box touches; per pixel, the Gaussians of its tile are blended front to back by camera
depth with alpha = min(ALPHA_MAX, opacity * exp(-d^T conic d / 2)), alphas under ALPHA_MIN
skipped, and a pixel stops at the first Gaussian that would take its transmittance under
T_MIN. Colour and depth are the alpha-weighted sums; what light is left shows the background.
"""

from dataclasses import dataclass

import torch

from services.splatter.gaussians import Gaussians

TILE_PX = 16
NEAR_M = 0.05
DILATION_PX2 = 0.3
ALPHA_MAX = 0.99
ALPHA_MIN = 1.0 / 255.0
T_MIN = 1e-4
SIGMAS = 3.0


@dataclass
class Camera:
    camera_from_world: torch.Tensor  # (4, 4), OpenCV camera (x right, y down, z forward)
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int


@dataclass
class Rendered:
    rgb: torch.Tensor  # (H, W, 3) in 0..1
    depth: torch.Tensor  # (H, W) alpha-weighted camera depth, metres (0 where nothing)
    alpha: torch.Tensor  # (H, W) accumulated opacity


@dataclass
class Projected:
    means_px: torch.Tensor  # (N, 2)
    conics: torch.Tensor  # (N, 3): a, b, c of the inverse 2D covariance [[a, b], [b, c]]
    depths: torch.Tensor  # (N,)
    radii_px: torch.Tensor  # (N,) 3-sigma, no gradient
    visible: torch.Tensor  # (N,) bool


def project(gaussians: Gaussians, camera: Camera) -> Projected:
    rotation, translation = camera.camera_from_world[:3, :3], camera.camera_from_world[:3, 3]
    points = gaussians.means @ rotation.T + translation
    x, y, z = points.unbind(-1)
    visible = z > NEAR_M
    z_safe = torch.where(visible, z, torch.ones_like(z))
    u, v = camera.fx * x / z_safe + camera.cx, camera.fy * y / z_safe + camera.cy
    zeros = torch.zeros_like(z_safe)
    jacobian = torch.stack(
        [
            torch.stack([camera.fx / z_safe, zeros, -camera.fx * x / z_safe**2], -1),
            torch.stack([zeros, camera.fy / z_safe, -camera.fy * y / z_safe**2], -1),
        ],
        -2,
    )  # (N, 2, 3)
    covariance = rotation @ gaussians.covariances() @ rotation.T
    projected = jacobian @ covariance @ jacobian.transpose(1, 2)
    a = projected[:, 0, 0] + DILATION_PX2
    b = projected[:, 0, 1]
    c = projected[:, 1, 1] + DILATION_PX2
    determinant = a * c - b * b
    visible = visible & (determinant > 0)
    determinant = torch.where(visible, determinant, torch.ones_like(determinant))
    conics = torch.stack([c / determinant, -b / determinant, a / determinant], -1)
    with torch.no_grad():
        middle = 0.5 * (a + c)
        largest = middle + torch.sqrt(torch.clamp(middle * middle - determinant, min=0.1))
        radii = torch.ceil(SIGMAS * torch.sqrt(largest))
        inside = (u + radii > 0) & (u - radii < camera.width) & (v + radii > 0) & (v - radii < camera.height)
        visible = visible & inside
    return Projected(torch.stack([u, v], -1), conics, z, radii, visible)


def _blend(pixels: torch.Tensor, order: torch.Tensor, projected: Projected, opacities, colours):
    """(P, 2) pixel centres, (K,) Gaussians front to back -> (rgb (P, 3), depth (P,), alpha (P,))."""
    offset = pixels[:, None, :] - projected.means_px[order][None]  # (P, K, 2)
    a, b, c = projected.conics[order].unbind(-1)
    power = -0.5 * (a * offset[..., 0] ** 2 + c * offset[..., 1] ** 2) - b * offset[..., 0] * offset[..., 1]
    alpha = torch.clamp(opacities[order] * torch.exp(torch.clamp(power, max=0.0)), max=ALPHA_MAX)
    alpha = torch.where((power <= 0) & (alpha >= ALPHA_MIN), alpha, torch.zeros_like(alpha))
    after = torch.cumprod(1.0 - alpha, dim=1)  # transmittance after each Gaussian
    before = torch.cat([torch.ones_like(after[:, :1]), after[:, :-1]], dim=1)
    weights = alpha * before * (after >= T_MIN)
    return weights @ colours[order], weights @ projected.depths[order], weights.sum(dim=1)


def render(gaussians: Gaussians, camera: Camera, background=(0.0, 0.0, 0.0)) -> Rendered:
    projected = project(gaussians, camera)
    opacities, colours = gaussians.opacities(), gaussians.colours()
    device, dtype = gaussians.means.device, gaussians.means.dtype
    tiles_x, tiles_y = -(-camera.width // TILE_PX), -(-camera.height // TILE_PX)
    grid_v, grid_u = torch.meshgrid(torch.arange(TILE_PX, device=device), torch.arange(TILE_PX, device=device),
                                    indexing="ij")  # fmt: skip
    tile_pixels = torch.stack([grid_u.reshape(-1), grid_v.reshape(-1)], -1).to(dtype) + 0.5  # pixel centres
    with torch.no_grad():
        u, v = projected.means_px[:, 0], projected.means_px[:, 1]
        radius = projected.radii_px
        first_x = torch.clamp(torch.floor((u - radius) / TILE_PX), 0, tiles_x - 1)
        last_x = torch.clamp(torch.floor((u + radius) / TILE_PX), 0, tiles_x - 1)
        first_y = torch.clamp(torch.floor((v - radius) / TILE_PX), 0, tiles_y - 1)
        last_y = torch.clamp(torch.floor((v + radius) / TILE_PX), 0, tiles_y - 1)
        by_depth = torch.argsort(torch.where(projected.visible, projected.depths, torch.inf))
    background = torch.as_tensor(background, dtype=dtype, device=device)
    rows = []
    for ty in range(tiles_y):
        row = []
        for tx in range(tiles_x):
            with torch.no_grad():
                covers = projected.visible & (first_x <= tx) & (last_x >= tx) & (first_y <= ty) & (last_y >= ty)
                order = by_depth[covers[by_depth]]
            pixels = tile_pixels + torch.tensor([tx * TILE_PX, ty * TILE_PX], dtype=dtype, device=device)
            if len(order) == 0:
                rgb = background.expand(TILE_PX * TILE_PX, 3)
                depth = alpha = torch.zeros(TILE_PX * TILE_PX, dtype=dtype, device=device)
            else:
                rgb, depth, alpha = _blend(pixels, order, projected, opacities, colours)
                rgb = rgb + (1.0 - alpha)[:, None] * background
            row.append(torch.cat([rgb, depth[:, None], alpha[:, None]], -1).reshape(TILE_PX, TILE_PX, 5))
        rows.append(torch.cat(row, dim=1))
    image = torch.cat(rows, dim=0)[: camera.height, : camera.width]
    return Rendered(image[..., :3], image[..., 3], image[..., 4])
