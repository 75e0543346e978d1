"""The `paper` profile's optimiser: Adam on PyTorch autograd, the distance field sampled by
grid_sample (the paper's configuration, spline_optimizer.py). torch is imported when a plan
first needs it, so that other profiles never load it."""

import time

import numpy as np

from services.planner.costs import CostParams, SurfaceDistanceField


def configure_torch(threads: int = 1) -> None:
    """Sets torch's CPU threads; call once at process start (changing it later slows loops
    3-15x). One thread is the fastest for the paper profile's small tensors on this CPU."""
    import torch

    torch.set_num_threads(threads)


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
    import torch.nn.functional as functional

    b0, _, b2, b3 = (torch.tensor(np.array(b), dtype=torch.float64) for b in bases)
    distance = torch.as_tensor(field.distance_m, dtype=torch.float64).permute(2, 1, 0)[None, None]  # (1,1,Z,Y,X)
    shape = torch.tensor(field.distance_m.shape, dtype=torch.float64)
    origin = torch.as_tensor(field.origin_world_m)
    start, goal = torch.as_tensor(control[:1]), torch.as_tensor(control[-1:])
    free = torch.nn.Parameter(torch.as_tensor(control[1:-1].copy()))
    optimiser = torch.optim.Adam([free], lr=learning_rate_m)
    params = cost
    n = b0.shape[0]
    for iteration in range(iterations):
        q = torch.cat([start, free, goal])
        points = b0 @ q
        index = ((points - origin) / field.cell_size_m - 0.5).clamp(min=0).minimum(shape - 1)
        grid = (2 * index / (shape - 1) - 1)[None, None, None]  # (1,1,1,N,3) as x, y, z
        d = functional.grid_sample(distance, grid, mode="bilinear", align_corners=True).reshape(-1)
        collision = (torch.relu(1 - d / params.margin_m) + params.alpha * torch.exp(-params.beta * d)).sum()
        steps = points[1:] - points[:-1]
        loss = (
            params.w_coll * collision
            + params.w_dist * (steps**2).sum() / seed_length_m
            + params.w_acc * ((b2 @ q) ** 2).sum() / n
            + params.w_jerk * ((b3 @ q) ** 2).sum() / n
        )
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if deadline_s is not None and iteration % 20 == 0 and time.monotonic() > deadline_s:
            break
    return torch.cat([start, free.detach(), goal]).numpy()
