"""A Gaussian splat's parameters as they are optimised: raw tensors, activated on use.

means (N, 3) world frame, metres; log_scales (N, 3) (scale = exp); quaternions (N, 4) w, x, y, z
(normalised on use); opacity_logits (N,) (opacity = sigmoid); sh_dc (N, 3) degree-0 spherical
harmonics, colour = 0.5 + SH_C0 * sh_dc, as the 3DGS .ply stores them (f_dc_0..2).
"""

from dataclasses import dataclass

import torch

SH_C0 = 0.28209479177387814


@dataclass
class Gaussians:
    means: torch.Tensor
    log_scales: torch.Tensor
    quaternions: torch.Tensor
    opacity_logits: torch.Tensor
    sh_dc: torch.Tensor

    def __len__(self) -> int:
        return self.means.shape[0]

    def parameters(self) -> list[torch.Tensor]:
        return [self.means, self.log_scales, self.quaternions, self.opacity_logits, self.sh_dc]

    def rotations(self) -> torch.Tensor:
        """(N, 3, 3) from the normalised quaternions."""
        w, x, y, z = torch.nn.functional.normalize(self.quaternions, dim=-1).unbind(-1)
        return torch.stack(
            [
                torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
            ],
            -2,
        )

    def colours(self) -> torch.Tensor:
        return (0.5 + SH_C0 * self.sh_dc).clamp(0.0, 1.0)

    def opacities(self) -> torch.Tensor:
        return torch.sigmoid(self.opacity_logits)

    def detached(self, requires_grad: bool = False) -> "Gaussians":
        return Gaussians(*(p.detach().clone().requires_grad_(requires_grad) for p in self.parameters()))
