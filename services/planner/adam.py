"""The `paper` profile's optimiser: Adam on PyTorch autograd, the distance field sampled by
grid_sample (the paper's configuration, spline_optimizer.py). torch is imported when a plan
first needs it, so that other profiles never load it."""

import time

import numpy as np

from liftnav.distance_field import SurfaceDistanceField
from services.planner.costs import CostParams


def configure_torch(threads: int = 1) -> None:
    """Sets torch's CPU threads; call once at process start (changing it later slows loops
    3-15x). One thread is the fastest for the paper profile's small tensors on this CPU."""
    import torch

    torch.set_num_threads(threads)


class TorchCost:
    """The trajectory cost of costs.py in torch, differentiable by autograd: the distance field
    sampled by grid_sample (trilinear between cell centres, clamped at the border cells)."""

    def __init__(self, bases, field: SurfaceDistanceField, cost: CostParams, seed_length_m: float) -> None:
        import torch

        if cost.form != "samples":
            raise ValueError(f"the torch cost is the paper's per-sample sums, not the {cost.form!r} form")
        self.b0, _, self.b2, self.b3 = (torch.tensor(np.array(b), dtype=torch.float64) for b in bases)
        self.distance = torch.as_tensor(field.distance_m, dtype=torch.float64).permute(2, 1, 0)[None, None]  # ZYX
        self.shape = torch.tensor(field.distance_m.shape, dtype=torch.float64)
        self.origin = torch.as_tensor(field.origin_world_m)
        self.cell_size_m = field.cell_size_m
        self.params, self.seed_length_m = cost, seed_length_m

    def __call__(self, q):
        """J at control points q (n, 3), a torch tensor."""
        import torch
        import torch.nn.functional as functional

        params, n = self.params, self.b0.shape[0]
        points = self.b0 @ q
        index = ((points - self.origin) / self.cell_size_m - 0.5).clamp(min=0).minimum(self.shape - 1)
        grid = (2 * index / (self.shape - 1) - 1)[None, None, None]  # (1,1,1,N,3) as x, y, z
        d = functional.grid_sample(self.distance, grid, mode="bilinear", align_corners=True).reshape(-1)
        collision = (torch.relu(1 - d / params.margin_m) + params.alpha * torch.exp(-params.beta * d)).sum()
        steps = points[1:] - points[:-1]
        return (
            params.w_coll * collision
            + params.w_dist * (steps**2).sum() / self.seed_length_m
            + params.w_acc * ((self.b2 @ q) ** 2).sum() / n
            + params.w_jerk * ((self.b3 @ q) ** 2).sum() / n
        )


def adam_control_points(
    control: np.ndarray,
    bases,
    field: SurfaceDistanceField,
    cost: CostParams,
    *,
    iterations: int,
    learning_rate_m: float,
    seed_length_m: float,
    deadline_s: float | None,
) -> np.ndarray:
    """The control points (n, 3) after `iterations` Adam steps on the cost, the first and last fixed."""
    import torch

    loss_of = TorchCost(bases, field, cost, seed_length_m)
    start, goal = torch.as_tensor(control[:1]), torch.as_tensor(control[-1:])
    free = torch.nn.Parameter(torch.as_tensor(control[1:-1].copy()))
    optimiser = torch.optim.Adam([free], lr=learning_rate_m)
    for iteration in range(iterations):
        loss = loss_of(torch.cat([start, free, goal]))
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if deadline_s is not None and iteration % 20 == 0 and time.monotonic() > deadline_s:
            break
    return torch.cat([start, free.detach(), goal]).numpy()
