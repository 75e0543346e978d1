"""B-spline trajectory optimisation (paper III-B): control points seeded from the A* path,
the first and last fixed at the exact start and goal, the rest moved to minimise the cost of
costs.py. Two profiles of the same cost:

- `paper`: as the paper: the raw A* cell path resampled into the control points (one per
  0.3 m, 12-40), Adam on PyTorch autograd, the distance field sampled by grid_sample, no check
  of the result. 300 iterations at a learning rate of 0.02 m (Adam moves a coordinate by about
  the learning rate per step). Measured on 10 demo-world queries (median cost relative to 500
  iterations): 0.01 m gives 1.45 / 1.19 / 1.11 at 100 / 200 / 300 iterations, 0.02 m
  1.40 / 1.28 / 1.17, 0.05 m 1.53 / 1.34 / 1.18: Adam is still descending at 300, which keeps the
  reference at ~0.4 s a plan on this CPU, near the paper's 0.36 s on an RTX 3090 (Table I).
- `fast`: A* first on the grid at twice the cell size (8x fewer cells; 4x fragmented the maze's
  free space), at full resolution when that has no path (a passage narrower than its cells),
  weighted (heuristic x 1.2: at most 20 % longer seeds, typically 1 %, for fewer expansions);
  its path pruned by line of sight as the seed (fewer, better placed control points: one per
  0.15 m, up to 160: at 0.25 m the degree-8 spline, each sample weighing 9 control points, could
  not follow the seed round a corner: the demo's "go to the tv" bulged 0.3 m out, 2.67 m against
  2.19 m at 0.15 m, in the same time); L-BFGS on the analytic gradient, compiled with the cost (lbfgs.py), at most
  150 iterations, stopping earlier when the gradient or the cost is flat; the result checked
  against the map (clearance >= r along the whole trajectory), the planner falling back when it
  fails (planning.py); a start inside the inflation layer but at least r from every surface is
  planned out of (escape.py) instead of being projected to the nearest free cell, and near the
  ends the collision margin eases to the start's and goal's own clearance (costs.end_margins): a
  pinned start inside the margin pushed the whole spline sideways (the demo's "go to the tv" swung
  1.3 m out).
"""

import time
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from liftnav.polyline import arclength_m, point_at
from services.planner.bspline import basis_matrices
from services.planner.costs import CostParams, SurfaceDistanceField, basis_band, end_margins
from services.planner.lbfgs import CONVERGED, LbfgsState, run_chunk


@dataclass(frozen=True)
class SplineProfile:
    name: str
    method: Literal["adam", "lbfgs"]
    iterations: int
    learning_rate_m: float = 0.02
    degree: int = 8
    control_spacing_m: float = 0.3
    min_control_points: int = 12
    max_control_points: int = 40
    samples: int = 200  # spline samples for the cost, at least
    samples_per_control_point: int = 4  # ... and at least this many per control point
    cost: CostParams = field(default_factory=CostParams)
    astar_heuristic_weight: float = 1.0
    prune_seed: bool = False  # line-of-sight pruning of the A* path before it seeds the control points
    coarse_factors: tuple[int, ...] = ()  # A* on the grid at these multiples of the cell size first (planning.py)
    lbfgs_memory: int = 10
    first_step_m: float = 0.05  # L-BFGS: the first step moves the most-pushed control point this far
    gtol: float = 1e-3  # L-BFGS stops when no gradient component exceeds this ...
    ftol: float = 1e-6  # ... or when an iteration lowers the cost by less than this fraction
    verify_clearance: bool = False  # check the spline against the map and fall back when it fails
    start_escape: bool = False  # a start in the inflation layer leaves it keeping r (escape.py), not projected
    end_ramp_m: float = 0.0  # the margin eases to the start's and goal's own clearance within this (costs.end_margins)


PAPER = SplineProfile("paper", method="adam", iterations=300)
LBFGS_CHUNK = 25  # iterations between two looks at the clock
FAST = SplineProfile(
    "fast",
    method="lbfgs",
    iterations=150,
    control_spacing_m=0.15,
    max_control_points=160,
    astar_heuristic_weight=1.2,
    coarse_factors=(2,),
    prune_seed=True,
    verify_clearance=True,
    start_escape=True,
    end_ramp_m=0.15,  # the cut-back, 1.5 r
)
PROFILES = {p.name: p for p in (PAPER, FAST)}


def configure_torch(threads: int = 1) -> None:
    """Sets torch's CPU threads; call once at process start (changing it later slows loops
    3-15x). One thread is the fastest for the paper profile's small tensors on this CPU."""
    import torch

    torch.set_num_threads(threads)


def seed_control_points(path_world_m: np.ndarray, profile: SplineProfile) -> np.ndarray:
    """Control points evenly spaced along the seed path, its ends included."""
    length = arclength_m(path_world_m)[-1]
    n = int(
        np.clip(np.ceil(length / profile.control_spacing_m) + 1, profile.min_control_points, profile.max_control_points)
    )
    return point_at(path_world_m, np.linspace(0.0, length, n))


def _adam(
    control: np.ndarray,
    bases,
    field: SurfaceDistanceField,
    profile: SplineProfile,
    seed_length_m: float,
    deadline_s: float | None,
) -> np.ndarray:
    import torch
    import torch.nn.functional as functional

    b0, _, b2, b3 = (torch.tensor(np.array(b), dtype=torch.float64) for b in bases)
    distance = torch.as_tensor(field.distance_m, dtype=torch.float64).permute(2, 1, 0)[None, None]  # (1,1,Z,Y,X)
    shape = torch.tensor(field.distance_m.shape, dtype=torch.float64)
    origin = torch.as_tensor(field.origin_world_m)
    start, goal = torch.as_tensor(control[:1]), torch.as_tensor(control[-1:])
    free = torch.nn.Parameter(torch.as_tensor(control[1:-1].copy()))
    optimiser = torch.optim.Adam([free], lr=profile.learning_rate_m)
    params = profile.cost
    n = b0.shape[0]
    for iteration in range(profile.iterations):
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


def _lbfgs(
    control: np.ndarray,
    bases,
    field: SurfaceDistanceField,
    profile: SplineProfile,
    seed_length_m: float,
    deadline_s: float | None,
) -> np.ndarray:
    b0, _, b2, b3 = bases
    band = basis_band(b0, b2, b3)
    margin_m = profile.cost.margin_m
    ends_m = field.sample(control[[0, -1]])[0]  # what the start and goal have, within [r, margin]
    start_margin_m, goal_margin_m = np.clip(ends_m, min(profile.cost.min_end_margin_m, margin_m), margin_m)
    margins_m = end_margins(
        b0 @ control, margin_m=margin_m, start_margin_m=start_margin_m, goal_margin_m=goal_margin_m,
        ramp_m=profile.end_ramp_m,
    )  # fmt: skip
    state = LbfgsState(control[1:-1].ravel(), profile.lbfgs_memory)
    weights = profile.cost.as_array()
    done = 0
    while done < profile.iterations:
        chunk = min(LBFGS_CHUNK, profile.iterations - done)
        status = run_chunk(
            state.x, state.f, state.g, state.s, state.y, state.rho, state.counters, chunk,
            profile.first_step_m, profile.gtol, profile.ftol, control[0], control[-1], b0, b2, b3, band,
            field.distance_m, field.origin_world_m, field.cell_size_m, weights, seed_length_m, margins_m,
        )  # fmt: skip
        done += chunk
        if status == CONVERGED or (deadline_s is not None and time.monotonic() > deadline_s):
            break
    return np.vstack([control[:1], state.x.reshape(-1, 3), control[-1:]])


def optimise_spline(
    seed_path_world_m: np.ndarray,
    field: SurfaceDistanceField,
    profile: SplineProfile,
    *,
    deadline_s: float | None = None,
    control_spacing_m: float | None = None,
) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """(control points (n, 3), bases (B0..B3 at evenly spaced u)) of the optimised spline."""
    if control_spacing_m is not None:
        profile = replace(profile, control_spacing_m=control_spacing_m)
    control = seed_control_points(seed_path_world_m, profile)
    samples = max(profile.samples, profile.samples_per_control_point * len(control))
    bases = basis_matrices(len(control), profile.degree, samples)
    seed_length = max(float(arclength_m(seed_path_world_m)[-1]), 1e-3)
    if profile.method == "adam":
        control = _adam(control, bases, field, profile, seed_length, deadline_s)
    else:
        control = _lbfgs(control, bases, field, profile, seed_length, deadline_s)
    return control, bases
