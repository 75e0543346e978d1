"""The torch rasterizer's blend compiled for the CPU (the `numba` backend): the same projection and
tile lists (torch_rasterizer.project and _tile_lists, so autograd still carries the gradient back
through the projection to the Gaussians), then one pass per pixel over its tile's depth-sorted
list, front to back, in compiled loops over the tiles in parallel; the backward walks each pixel's
list back to front, as 3DGS's CUDA backward does, recovering the transmittance from the one stored
at the end. Why: the tensor blend does (tiles x 256 x 16) work per chunk whether a pixel has
stopped or not; here a pixel stops at its own last Gaussian (measured in `liftnav bench splat`).

Per-pair gradients (one tile and one Gaussian) are written without races and summed per Gaussian
with index_add. The blend's arithmetic is the torch rasterizer's: alpha = min(ALPHA_MAX,
opacity * exp(power)), alphas under ALPHA_MIN skipped, a pixel stops before the Gaussian that
would take its transmittance under T_MIN.
"""

import time

import numpy as np
import torch

from liftnav.compiled import numba
from services.splatter.gaussians import Gaussians
from services.splatter.torch_rasterizer import (
    ALPHA_MAX,
    ALPHA_MIN,
    T_MIN,
    TILE_PX,
    Camera,
    Rendered,
    _tile_lists,
    project,
)

FEATURES = 4  # what a pixel blends: r, g, b, camera depth
# a list entry, packed in tile order so a pixel's walk reads memory in sequence:
# u, v, half conic a, b, c, opacity, the power under which alpha < ALPHA_MIN, then the features
U, V, A, B, C, OPACITY, MIN_POWER, FEATURE = range(8)


@numba.njit(parallel=True, cache=True)
def _packed(means_px, half_conics, opacities, features, pair_ids):
    packed = np.empty((pair_ids.shape[0], FEATURE + FEATURES), dtype=features.dtype)
    for i in numba.prange(pair_ids.shape[0]):
        g = pair_ids[i]
        packed[i, U], packed[i, V] = means_px[g, 0], means_px[g, 1]
        packed[i, A], packed[i, B], packed[i, C] = half_conics[g, 0], half_conics[g, 1], half_conics[g, 2]
        packed[i, OPACITY] = opacities[g]
        packed[i, MIN_POWER] = np.log(ALPHA_MIN / max(opacities[g], 1e-30))  # exp(power) is skipped under it
        for f in range(FEATURES):
            packed[i, FEATURE + f] = features[g, f]
    return packed


@numba.njit(parallel=True, cache=True, fastmath=True)
def _blend_forward(packed, pair_start, pair_count, tiles_x, width, height):
    """(blended (H, W, 4), transmittance (H, W), contributors (H, W): list entries a pixel walked)."""
    blended = np.zeros((height, width, FEATURES), dtype=packed.dtype)
    transmittance = np.ones((height, width), dtype=packed.dtype)
    contributors = np.zeros((height, width), dtype=np.int32)
    for tile in numba.prange(pair_start.shape[0]):
        start, count = pair_start[tile], pair_count[tile]
        if count == 0:
            continue
        u0, v0 = (tile % tiles_x) * TILE_PX, (tile // tiles_x) * TILE_PX
        for v in range(v0, min(v0 + TILE_PX, height)):
            for u in range(u0, min(u0 + TILE_PX, width)):
                t = 1.0
                walked = 0
                for k in range(start, start + count):
                    dx, dy = u - packed[k, U], v - packed[k, V]
                    power = dx * (packed[k, A] * dx + packed[k, B] * dy) + packed[k, C] * dy * dy
                    if power < packed[k, MIN_POWER]:
                        continue
                    alpha = min(ALPHA_MAX, packed[k, OPACITY] * np.exp(power))
                    if alpha < ALPHA_MIN:
                        continue
                    after = t * (1.0 - alpha)
                    if after < T_MIN:
                        walked = k - start  # this Gaussian is not blended: the pixel stops before it
                        break
                    for f in range(FEATURES):
                        blended[v, u, f] += alpha * t * packed[k, FEATURE + f]
                    t = after
                    walked = k - start + 1
                transmittance[v, u] = t
                contributors[v, u] = walked
    return blended, transmittance, contributors


@numba.njit(parallel=True, cache=True, fastmath=True)
def _blend_backward(packed, pair_start, pair_count, tiles_x, transmittance, contributors, grad_blended,
                    grad_transmittance):  # fmt: skip
    """Per list entry: d/d(mean u, v), d/d(half conic a, b, c), d/d opacity, d/d features (4)."""
    height, width = transmittance.shape
    grads = np.zeros((packed.shape[0], 6 + FEATURES), dtype=packed.dtype)
    for tile in numba.prange(pair_start.shape[0]):
        start = pair_start[tile]
        if pair_count[tile] == 0:
            continue
        u0, v0 = (tile % tiles_x) * TILE_PX, (tile // tiles_x) * TILE_PX
        behind = np.zeros(FEATURES, dtype=packed.dtype)  # over the blended Gaussians behind: sum of w_j f_j / T
        for v in range(v0, min(v0 + TILE_PX, height)):
            for u in range(u0, min(u0 + TILE_PX, width)):
                t_final = transmittance[v, u]
                t = t_final
                behind[:] = 0.0
                for k in range(start + contributors[v, u] - 1, start - 1, -1):
                    dx, dy = u - packed[k, U], v - packed[k, V]
                    a, b, c = packed[k, A], packed[k, B], packed[k, C]
                    power = dx * (a * dx + b * dy) + c * dy * dy
                    if power < packed[k, MIN_POWER]:
                        continue
                    gaussian = np.exp(power)
                    raw = packed[k, OPACITY] * gaussian
                    alpha = min(ALPHA_MAX, raw)
                    if alpha < ALPHA_MIN:
                        continue
                    t = t / (1.0 - alpha)  # the light this pixel had before Gaussian k
                    grad_alpha = 0.0
                    for f in range(FEATURES):
                        feature = packed[k, FEATURE + f]
                        grads[k, 6 + f] += alpha * t * grad_blended[v, u, f]
                        grad_alpha += (feature - behind[f]) * t * grad_blended[v, u, f]
                        behind[f] = alpha * feature + (1.0 - alpha) * behind[f]
                    grad_alpha -= grad_transmittance[v, u] * t_final / (1.0 - alpha)
                    if raw >= ALPHA_MAX:
                        continue  # clamped: no gradient to the opacity or the footprint
                    grads[k, 5] += gaussian * grad_alpha
                    grad_power = raw * grad_alpha
                    grads[k, 0] -= (2.0 * a * dx + b * dy) * grad_power
                    grads[k, 1] -= (b * dx + 2.0 * c * dy) * grad_power
                    grads[k, 2] += dx * dx * grad_power
                    grads[k, 3] += dx * dy * grad_power
                    grads[k, 4] += dy * dy * grad_power
    return grads


class _Blend(torch.autograd.Function):
    @staticmethod
    def forward(ctx, means_px, half_conics, opacities, features, pair_ids, pair_start, pair_count, shape):
        tiles_x, width, height = shape
        arrays = [x.detach().contiguous().numpy() for x in (means_px, half_conics, opacities, features)]
        packed = _packed(*arrays, pair_ids.numpy())
        lists = (pair_start.numpy(), pair_count.numpy())
        blended, transmittance, contributors = _blend_forward(packed, *lists, tiles_x, width, height)
        ctx.saved = (packed, lists, tiles_x, transmittance, contributors, pair_ids, means_px.shape[0])
        return torch.from_numpy(blended), torch.from_numpy(transmittance)

    @staticmethod
    def backward(ctx, grad_blended, grad_transmittance):
        packed, lists, tiles_x, transmittance, contributors, pair_ids, n = ctx.saved
        grads = _blend_backward(packed, *lists, tiles_x, transmittance, contributors,
                                grad_blended.contiguous().numpy(), grad_transmittance.contiguous().numpy())  # fmt: skip
        grads = torch.from_numpy(grads)
        per_gaussian = torch.zeros(n, grads.shape[1], dtype=grads.dtype).index_add_(0, pair_ids, grads)
        grad_means, grad_conics, grad_opacity, grad_features = per_gaussian.split([2, 3, 1, FEATURES], dim=1)
        return grad_means, grad_conics, grad_opacity[:, 0], grad_features, None, None, None, None


def render(gaussians: Gaussians, camera: Camera, background=(0.0, 0.0, 0.0)) -> Rendered:
    """The torch rasterizer's image, on the CPU, from compiled loops (in the Gaussians' dtype)."""
    if gaussians.means.device.type != "cpu":
        raise ValueError("the numba rasterizer runs on the CPU; on CUDA use the torch or gsplat backend")
    projected = project(gaussians, camera)
    tiles_x, tiles_y = -(-camera.width // TILE_PX), -(-camera.height // TILE_PX)
    with torch.no_grad():
        pair_ids, pair_start, pair_count = _tile_lists(projected, tiles_x, tiles_y)
    dtype = gaussians.means.dtype
    half_conics = projected.conics * torch.tensor([-0.5, -1.0, -0.5], dtype=dtype)
    features = torch.cat([gaussians.colours(), projected.depths[:, None]], -1)
    blended, transmittance = _Blend.apply(projected.means_px, half_conics, gaussians.opacities(), features, pair_ids,
                                          pair_start, pair_count, (tiles_x, camera.width, camera.height))  # fmt: skip
    background = torch.as_tensor(background, dtype=dtype)
    rgb = blended[..., :3] + transmittance[..., None] * background
    return Rendered(rgb, blended[..., 3], 1.0 - transmittance)


def warm_up() -> float:
    """Compiles the kernels (or loads them from numba's cache) on one Gaussian, forward and backward,
    so that the first keyframe does not wait for the compiler; seconds taken."""
    started = time.perf_counter()
    g = Gaussians(torch.tensor([[0.0, 0.0, 1.0]]), torch.full((1, 3), -3.0), torch.tensor([[1.0, 0.0, 0.0, 0.0]]),
                  torch.zeros(1), torch.zeros(1, 3)).detached(requires_grad=True)  # fmt: skip
    render(g, Camera(torch.eye(4), 16.0, 16.0, 8.0, 8.0, 16, 16)).rgb.sum().backward()
    return time.perf_counter() - started
