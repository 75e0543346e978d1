"""Photometric losses of the splat's optimisation: L1, D-SSIM (an 11-px Gaussian window, as 3DGS
uses) and PSNR for reports."""

import torch

WINDOW_PX, WINDOW_SIGMA_PX = 11, 1.5
C1, C2 = 0.01**2, 0.03**2


def _window(device, dtype) -> torch.Tensor:
    """The 1D Gaussian taps (3, 1, 1, WINDOW_PX): the 2D window is separable, blurred rows then columns."""
    x = torch.arange(WINDOW_PX, device=device, dtype=dtype) - WINDOW_PX // 2
    g = torch.exp(-(x**2) / (2 * WINDOW_SIGMA_PX**2))
    return (g / g.sum()).expand(3, 1, 1, WINDOW_PX).contiguous()


def ssim(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Mean SSIM of two (H, W, 3) images in 0..1."""
    x, y = a.permute(2, 0, 1)[None], b.permute(2, 0, 1)[None]
    w = _window(a.device, a.dtype)

    def blur(t):
        rows = torch.nn.functional.conv2d(t, w, padding=(0, WINDOW_PX // 2), groups=3)
        return torch.nn.functional.conv2d(rows, w.transpose(2, 3), padding=(WINDOW_PX // 2, 0), groups=3)

    mu_x, mu_y = blur(x), blur(y)
    var_x, var_y = blur(x * x) - mu_x**2, blur(y * y) - mu_y**2
    cov = blur(x * y) - mu_x * mu_y
    value = ((2 * mu_x * mu_y + C1) * (2 * cov + C2)) / ((mu_x**2 + mu_y**2 + C1) * (var_x + var_y + C2))
    return value.mean()


def psnr_db(a: torch.Tensor, b: torch.Tensor) -> float:
    mse = float(torch.mean((a - b) ** 2))
    return 10.0 * float(torch.log10(torch.tensor(1.0 / max(mse, 1e-10))))


def photometric(rendered: torch.Tensor, target: torch.Tensor, *, ssim_weight: float = 0.2) -> torch.Tensor:
    """(1 - w) L1 + w (1 - SSIM), 3DGS's colour loss."""
    return (1 - ssim_weight) * torch.abs(rendered - target).mean() + ssim_weight * (1 - ssim(rendered, target))
