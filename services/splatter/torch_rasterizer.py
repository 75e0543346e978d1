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
FRUSTUM_MARGIN = 1.3
CHUNK = 16  # Gaussians per tile blended in one step (measured: 16 beats 32 and 64, and doubling steps)


@dataclass
class Camera:
    camera_from_world: torch.Tensor  # (4, 4), OpenCV camera (x right, y down, z forward)
    # OpenCV intrinsics, as CameraIntrinsics holds them: the top-left pixel's centre is (0, 0)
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
    # 3DGS's guard: the Jacobian of a Gaussian far outside the view (near the camera plane, off to
    # the side) is taken at the edge of a 1.3x wider frustum, else its footprint would span the
    # image as a fog; such a Gaussian's centre is off-screen, so it is culled below
    limit_x = FRUSTUM_MARGIN * 0.5 * camera.width / camera.fx
    limit_y = FRUSTUM_MARGIN * 0.5 * camera.height / camera.fy
    tx = torch.clamp(x / z_safe, -limit_x, limit_x) * z_safe
    ty = torch.clamp(y / z_safe, -limit_y, limit_y) * z_safe
    # the 2D covariance J W R S (J W R S)^T, written out: batched 3 x 3 products are slow on a CPU
    w_r = (rotation @ gaussians.rotations().permute(1, 0, 2).reshape(3, -1)).reshape(3, -1, 3).permute(1, 0, 2)
    scales = torch.exp(gaussians.log_scales)
    row_u = (camera.fx / z_safe)[:, None] * w_r[:, 0] - (camera.fx * tx / z_safe**2)[:, None] * w_r[:, 2]
    row_v = (camera.fy / z_safe)[:, None] * w_r[:, 1] - (camera.fy * ty / z_safe**2)[:, None] * w_r[:, 2]
    row_u, row_v = row_u * scales, row_v * scales
    a = (row_u * row_u).sum(-1) + DILATION_PX2
    b = (row_u * row_v).sum(-1)
    c = (row_v * row_v).sum(-1) + DILATION_PX2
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


def _tile_lists(projected: Projected, tiles_x: int, tiles_y: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Every (tile, Gaussian) pair whose 3-sigma box touches the tile, sorted by tile and then by
    depth, as gsplat's intersection step: (Gaussian ids (I,), first pair of each tile (tiles,),
    pairs per tile (tiles,))."""
    device = projected.depths.device
    ids = torch.nonzero(projected.visible).squeeze(1)
    u, v, radius = projected.means_px[ids, 0].detach(), projected.means_px[ids, 1].detach(), projected.radii_px[ids]
    first_x = torch.clamp(torch.floor((u - radius) / TILE_PX), 0, tiles_x - 1).long()
    last_x = torch.clamp(torch.floor((u + radius) / TILE_PX), 0, tiles_x - 1).long()
    first_y = torch.clamp(torch.floor((v - radius) / TILE_PX), 0, tiles_y - 1).long()
    last_y = torch.clamp(torch.floor((v + radius) / TILE_PX), 0, tiles_y - 1).long()
    span_x = last_x - first_x + 1
    per_gaussian = span_x * (last_y - first_y + 1)
    pair_gaussian = torch.repeat_interleave(torch.arange(len(ids), device=device), per_gaussian)
    starts = torch.cumsum(per_gaussian, 0) - per_gaussian
    local = torch.arange(len(pair_gaussian), device=device) - starts[pair_gaussian]
    tile = (first_y[pair_gaussian] + local // span_x[pair_gaussian]) * tiles_x + first_x[pair_gaussian]
    tile = tile + local % span_x[pair_gaussian]
    depth_rank = torch.empty_like(ids)
    depth_rank[torch.argsort(projected.depths[ids].detach())] = torch.arange(len(ids), device=device)
    order = torch.argsort(tile * max(len(ids), 1) + depth_rank[pair_gaussian])
    counts = torch.bincount(tile, minlength=tiles_x * tiles_y)
    return ids[pair_gaussian[order]], torch.cumsum(counts, 0) - counts, counts


def render(gaussians: Gaussians, camera: Camera, background=(0.0, 0.0, 0.0)) -> Rendered:
    """Every tile at once, CHUNK Gaussians at a time front to back; a tile stops once all its pixels
    are saturated (gsplat's early stop), so the work follows what is seen, not what is behind it."""
    projected = project(gaussians, camera)
    opacities, colours = gaussians.opacities(), gaussians.colours()
    device, dtype = gaussians.means.device, gaussians.means.dtype
    tiles_x, tiles_y = -(-camera.width // TILE_PX), -(-camera.height // TILE_PX)
    n_tiles, n_pixels = tiles_x * tiles_y, TILE_PX * TILE_PX
    with torch.no_grad():
        pair_ids, pair_start, pair_count = _tile_lists(projected, tiles_x, tiles_y)
        grid_v, grid_u = torch.meshgrid(torch.arange(TILE_PX, device=device), torch.arange(TILE_PX, device=device),
                                        indexing="ij")  # fmt: skip
        tile_index = torch.arange(n_tiles, device=device)
        lane = torch.arange(CHUNK, device=device)
        origin = torch.stack([tile_index % tiles_x, tile_index // tiles_x], -1) * TILE_PX
        pixels_px = (origin[:, None, :] + torch.stack([grid_u.reshape(-1), grid_v.reshape(-1)], -1)).to(dtype)
    transmittance = torch.ones(n_tiles, n_pixels, dtype=dtype, device=device)
    half_conics = projected.conics * torch.tensor([-0.5, -1.0, -0.5], dtype=dtype, device=device)
    features = torch.cat([colours, projected.depths[:, None]], -1)  # (N, 4): what a pixel blends, r g b depth
    blended = torch.zeros(n_tiles, n_pixels, 4, dtype=dtype, device=device)
    active = tile_index[pair_count > 0]
    stopped = torch.zeros(n_tiles, n_pixels, dtype=torch.bool, device=device)
    saturated = torch.zeros(n_tiles, dtype=torch.bool, device=device)
    for first in range(0, int(pair_count.max()) if len(pair_ids) else 0, CHUNK):
        with torch.no_grad():
            active = active[(pair_count[active] > first) & ~saturated[active]]
            if not len(active):
                break
            slot = first + lane
            in_list = slot[None, :] < pair_count[active, None]  # (A, C)
            ids = pair_ids[torch.where(in_list, pair_start[active, None] + slot[None, :], 0)]
        dx = pixels_px[active, :, None, 0] - projected.means_px[ids, 0][:, None, :]  # (A, P, C)
        dy = pixels_px[active, :, None, 1] - projected.means_px[ids, 1][:, None, :]
        a, b, c = (half_conics[ids, k][:, None, :] for k in range(3))
        power = dx * (a * dx + b * dy) + c * dy * dy  # -d^T conic d / 2 <= 0: the conic is positive definite
        opacity = torch.where(in_list, opacities[ids], torch.zeros_like(opacities[ids]))  # the list's padding: 0
        alpha = torch.clamp(opacity[:, None, :] * torch.exp(power), max=ALPHA_MAX)
        alpha = torch.where(alpha >= ALPHA_MIN, alpha, torch.zeros_like(alpha))
        carried = transmittance[active][..., None]  # (A, P, 1)
        live = ~stopped[active]
        after = carried * torch.cumprod(1.0 - alpha, dim=2)
        before = torch.cat([carried, after[..., :-1]], dim=2)
        weights = alpha * before * ((after >= T_MIN) & live[..., None])
        blended = blended.index_add(0, active, torch.bmm(weights, features[ids]))
        with torch.no_grad():
            stops_here = live & (after[..., -1] < T_MIN)
        # a pixel that stops keeps the light it had before the Gaussian that would have taken it
        # under T_MIN (the weights telescope: their sum is the light given away)
        kept = torch.where(live & ~stops_here, after[..., -1], carried[..., 0] - weights.sum(dim=2))
        transmittance = transmittance.index_copy(0, active, kept)
        with torch.no_grad():
            stopped[active] = stopped[active] | stops_here
            saturated = stopped.all(dim=1)
    alpha_sum = 1.0 - transmittance
    background = torch.as_tensor(background, dtype=dtype, device=device)
    rgb = blended[..., :3] + transmittance[..., None] * background
    image = torch.cat([rgb, blended[..., 3:], alpha_sum[..., None]], -1)
    image = image.reshape(tiles_y, tiles_x, TILE_PX, TILE_PX, 5).permute(0, 2, 1, 3, 4)
    image = image.reshape(tiles_y * TILE_PX, tiles_x * TILE_PX, 5)[: camera.height, : camera.width]
    return Rendered(image[..., :3], image[..., 3], image[..., 4])
