"""The splat's rasterizers behind one call, render(gaussians, camera, background) -> Rendered:
`torch` (torch_rasterizer.py: plain PyTorch, CPU or CUDA, the reference), `numba` (its blend
compiled for the CPU, numba_rasterizer.py) and `gsplat` (its CUDA kernels, Apache-2.0,
`pip install .[gsplat]` beside a CUDA build of torch). `auto` takes numba on a CPU and gsplat
where CUDA and the package are both there (else torch), and says in the log when it cannot.

gsplat's pixel centres sit at +0.5 (the top-left pixel's centre is (0.5, 0.5)); LiftNav's
intrinsics are OpenCV's (centre (0, 0)), so its principal point goes to gsplat 0.5 px further.
Its "RGB+ED" mode gives the expected depth (divided by alpha); Rendered.depth is the alpha-weighted
sum, as the torch rasterizer's.
"""

import logging
from collections.abc import Callable
from typing import Literal

import torch

from services.splatter import numba_rasterizer
from services.splatter.gaussians import Gaussians
from services.splatter.torch_rasterizer import DILATION_PX2, NEAR_M, Camera, Rendered
from services.splatter.torch_rasterizer import render as torch_render

log = logging.getLogger(__name__)
Backend = Literal["auto", "torch", "numba", "gsplat"]
Render = Callable[..., Rendered]


def gsplat_render(gaussians: Gaussians, camera: Camera, background=(0.0, 0.0, 0.0)) -> Rendered:
    from gsplat import rasterization

    device, dtype = gaussians.means.device, gaussians.means.dtype
    k = torch.tensor([[camera.fx, 0.0, camera.cx + 0.5], [0.0, camera.fy, camera.cy + 0.5], [0.0, 0.0, 1.0]],
                     dtype=dtype, device=device)  # fmt: skip
    colours, alphas, _ = rasterization(
        gaussians.means,
        torch.nn.functional.normalize(gaussians.quaternions, dim=-1),  # w, x, y, z, as gsplat takes them
        torch.exp(gaussians.log_scales),
        gaussians.opacities(),
        gaussians.colours(),
        camera.camera_from_world[None].to(dtype),
        k[None],
        camera.width,
        camera.height,
        near_plane=NEAR_M,
        eps2d=DILATION_PX2,
        packed=False,
        backgrounds=torch.as_tensor(background, dtype=dtype, device=device)[None],
        render_mode="RGB+ED",
    )
    alpha = alphas[0, ..., 0]
    return Rendered(colours[0, ..., :3], colours[0, ..., 3] * alpha, alpha)


def gsplat_available() -> str | None:
    """None when gsplat can run here, else why not (a sentence)."""
    if not torch.cuda.is_available():
        return "torch finds no CUDA device"
    try:
        import gsplat  # noqa: F401
    except ImportError:
        return "the gsplat package is not installed (pip install .[gsplat], beside a CUDA build of torch)"
    return None


def choose(backend: Backend, device: str) -> tuple[str, Render]:
    """(the backend's name, its render function); ValueError when gsplat is asked for and cannot run."""
    if backend == "torch":
        return "torch", torch_render
    if backend == "numba" or (backend == "auto" and device == "cpu"):
        if device != "cpu":
            raise ValueError(f"SPLATTER_BACKEND=numba runs on the CPU, not on {device}: use torch or gsplat there")
        return "numba", numba_rasterizer.render
    why_not = gsplat_available() if device == "cuda" else f"the splatter runs on {device}, gsplat needs CUDA"
    if why_not is None:
        return "gsplat", gsplat_render
    if backend == "gsplat":
        raise ValueError(f"SPLATTER_BACKEND=gsplat cannot run: {why_not}")
    log.info("rasterizer: torch (gsplat not used: %s)", why_not)
    return "torch", torch_render
