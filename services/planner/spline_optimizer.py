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
- `fast`: A* at full resolution over the whole grid, guided by landmark distances on the grid
  four times coarser (planning.py, landmarks.py; until a map's landmarks are made, first on that
  coarse grid, where a coarse cell is passable when any of its cells is free, then in a corridor
  around its path), weighted (heuristic x 2 guided, x 1.2 otherwise); its path pruned by line of
  sight as the seed; the control points every 0.3 m (up to 400, a 120 m path), placed at the
  knots' Greville abscissae along the seed (evenly spaced ones bunched the clamped spline's
  parameter near its ends: the benchmark's max jerk sat there); the cost's terms as integrals
  over the curve (costs.py, form `integral`: repulsion per metre of arclength, the length, squared
  jerk over time, so that a bend's shape depends neither on the sample count nor on the length
  of the path it lies on); L-BFGS on the analytic gradient,
  compiled with the cost (lbfgs.py), at most 300 iterations (fewer past 66 control points, 150
  from 133: lbfgs_iterations), stopping earlier when the gradient or the cost is flat (the
  settings and what they were measured against: docs/decisions/0003-fast-planner-profile.md);
  the result checked against the map (clearance >= r along the whole trajectory), the planner
  falling back when it fails (planning.py); a start inside the
  inflation layer but at least r from every surface is planned out of (escape.py) instead of
  being projected to the nearest free cell, and near the ends the collision margin eases to the
  start's and goal's own clearance (costs.end_margins): a pinned start inside the margin pushed
  the whole spline sideways (the demo's "go to the tv" swung 1.3 m out).
- `fast-sums`: `fast` before issue 37 (the paper's per-sample sums, control points evenly every
  0.15 m), kept to be measured beside it.
"""

import time
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from liftnav.distance_field import SurfaceDistanceField, keeps_radius
from liftnav.polyline import arclength_m, path_length_m, point_at
from services.planner.adam import adam_control_points
from services.planner.bspline import basis_matrices, greville_abscissae
from services.planner.costs import CostParams, basis_band, end_margins
from services.planner.lbfgs import CONVERGED, LbfgsState, run_chunk
from services.planner.timing import time_spline
from services.planner.trajectory import SEED_ONLY, PathJob, PlannedPath, seed_path, trajectory_clearance_m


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
    corridor_factor: int = 0  # >0: A* guided by landmarks on a grid this much coarser, or in its corridor (planning.py)
    lbfgs_memory: int = 10
    first_step_m: float = 0.05  # L-BFGS: the first step moves the most-pushed control point this far
    gtol: float = 1e-3  # L-BFGS stops when no gradient component exceeds this ...
    ftol: float = 1e-6  # ... or when an iteration lowers the cost by less than this fraction
    verify_clearance: bool = False  # check the spline against the map and fall back when it fails
    start_escape: bool = False  # a start in the inflation layer leaves it keeping r (escape.py), not projected
    end_ramp_m: float = 0.0  # the margin eases to the start's and goal's own clearance within this (costs.end_margins)
    max_detour: float | None = None  # verified: a spline longer than this x its seed (+ DETOUR_SLACK_M) is not used
    point_iterations: int | None = None  # L-BFGS: iterations x control points at most, iterations // 2 at least
    seed_at_greville: bool = False  # control points at the knots' Greville abscissae along the seed, not evenly

    def path(self, job: PathJob) -> PlannedPath:
        """The optimised spline trajectory (the planner profile protocol, profiles.py); the A*
        path instead, with the reason, when the profile verifies the spline and it fails: it comes
        closer than the robot radius to the map, or it detours."""
        path = spline_path(job, self)
        reason = None
        if path is None:
            reason = f"the {self.name} spline came closer than the robot radius to a mapped surface"
        elif self.max_detour is not None:
            seed_m = path_length_m(np.vstack([job.way_out_world_m, job.skeleton_world_m, job.goal_world_m]))
            spline_m = path_length_m(path.points_world_m)
            if spline_m > self.max_detour * seed_m + DETOUR_SLACK_M:
                reason = (f"the {self.name} spline was {spline_m:.2f} m long, its A* seed {seed_m:.2f} m "
                          f"(at most {self.max_detour} x)")  # fmt: skip
        if reason is not None:
            path = seed_path(job, SEED_ONLY, fallback_reason=reason)
        return path


PAPER = SplineProfile("paper", method="adam", iterations=300)
DETOUR_SLACK_M = 0.1  # a seed's corners smoothed: a short path may lengthen by this much
LBFGS_CHUNK = 25  # iterations between two looks at the clock
FAST = SplineProfile(
    "fast",
    method="lbfgs",
    iterations=300,
    point_iterations=20_000,  # 300 iterations up to 66 control points (20 m), 150 from 133 (40 m)
    control_spacing_m=0.3,
    max_control_points=400,  # 120 m at 0.3 m: a floor's long seeds keep their density
    cost=CostParams(form="integral", w_coll=100.0, w_dist=3.0, w_acc=0.0, w_jerk=1.0),
    seed_at_greville=True,
    astar_heuristic_weight=1.2,
    corridor_factor=4,
    prune_seed=True,
    verify_clearance=True,
    start_escape=True,
    end_ramp_m=0.15,  # the cut-back, 1.5 r
    max_detour=1.3,  # a guard: it fires on none of bench planner's queries since the integral cost
)
# `fast` as it was before issue 37, kept to be measured beside it (bench planner --profiles
# paper,fast-sums,fast): the paper's per-sample sums, control points evenly every 0.15 m.
FAST_SUMS = replace(
    FAST, name="fast-sums", iterations=150, point_iterations=None, control_spacing_m=0.15,
    cost=CostParams(), seed_at_greville=False,
)  # fmt: skip


def seed_control_points(path_world_m: np.ndarray, profile: SplineProfile) -> np.ndarray:
    """Control points along the seed path, its ends included: evenly spaced, or at the Greville
    abscissae of the clamped knots (greville_abscissae) with profile.seed_at_greville."""
    length = arclength_m(path_world_m)[-1]
    n = int(
        np.clip(np.ceil(length / profile.control_spacing_m) + 1, profile.min_control_points, profile.max_control_points)
    )
    u = greville_abscissae(n, profile.degree) if profile.seed_at_greville else np.linspace(0.0, 1.0, n)
    return point_at(path_world_m, u * length)


def _lbfgs(
    control: np.ndarray,
    bases,
    field: SurfaceDistanceField,
    profile: SplineProfile,
    seed_length_m: float,
    deadline_s: float | None,
) -> np.ndarray:
    b0, b1, b2, b3 = bases
    band = basis_band(b0, b1, b2, b3)
    margin_m = profile.cost.margin_m
    ends_m = field.sample(control[[0, -1]])[0]  # what the start and goal have, within [r, margin]
    start_margin_m, goal_margin_m = np.clip(ends_m, min(profile.cost.min_end_margin_m, margin_m), margin_m)
    margins_m = end_margins(
        b0 @ control, margin_m=margin_m, start_margin_m=start_margin_m, goal_margin_m=goal_margin_m,
        ramp_m=profile.end_ramp_m,
    )  # fmt: skip
    state = LbfgsState(control[1:-1].ravel(), profile.lbfgs_memory)
    objective_args = (
        control[0], control[-1], b0, b1, b2, b3, band, field.distance_m, field.origin_world_m, field.cell_size_m,
        profile.cost.coefficients(len(b0), seed_length_m), profile.cost.quadrature_weights(len(b0)), margins_m,
    )  # fmt: skip
    iterations = lbfgs_iterations(profile, len(control))
    done = 0
    while done < iterations:
        chunk = min(LBFGS_CHUNK, iterations - done)
        status = run_chunk(
            state.x, state.f, state.g, state.s, state.y, state.rho, state.counters, chunk,
            profile.first_step_m, profile.gtol, profile.ftol, objective_args,
        )  # fmt: skip
        done += chunk
        if status == CONVERGED or (deadline_s is not None and time.monotonic() > deadline_s):
            break
    return np.vstack([control[:1], state.x.reshape(-1, 3), control[-1:]])


def lbfgs_iterations(profile: SplineProfile, n_control_points: int) -> int:
    """The L-BFGS iteration budget: profile.iterations, fewer for a long spline when the profile
    caps iterations x control points (an iteration's cost grows with the control points)."""
    if profile.point_iterations is None:
        return profile.iterations
    return int(np.clip(profile.point_iterations // n_control_points, profile.iterations // 2, profile.iterations))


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
        control = adam_control_points(
            control, bases, field, profile.cost, iterations=profile.iterations,
            learning_rate_m=profile.learning_rate_m, seed_length_m=seed_length, deadline_s=deadline_s,
        )  # fmt: skip
    else:
        control = _lbfgs(control, bases, field, profile, seed_length, deadline_s)
    return control, bases


def spline_path(job: PathJob, profile: SplineProfile) -> PlannedPath | None:
    """The optimised spline trajectory from where the way out ends, the way out flown first,
    or None when the profile verifies it and it fails: the whole trajectory, end links and the way
    out included, must keep the robot radius from the map (also after one retry with control
    points twice as dense)."""
    start, goal = job.way_out_world_m[-1], job.goal_world_m  # start: exact, or where the way out ends
    seed = np.vstack([start, job.skeleton_world_m, goal])
    clock = time.perf_counter()
    spacings = [profile.control_spacing_m]
    if profile.verify_clearance:
        spacings.append(profile.control_spacing_m / 2)
    for spacing_m in spacings:
        control, bases = optimise_spline(
            seed, job.grid.surface_distance, profile, deadline_s=job.deadline_s, control_spacing_m=spacing_m
        )
        samples = bases[0] @ control
        s = arclength_m(samples)
        kept = np.flatnonzero((s >= job.inflation_m) & (s <= s[-1] - job.inflation_m))
        if len(kept) < 2:  # shorter than the two cut-backs: keep its middle
            kept = np.array([len(s) // 2 - 1, len(s) // 2])
        derivatives = tuple((b @ control)[kept] for b in bases)  # not b[kept] @: that copied each basis matrix
        timed = time_spline(
            start,
            derivatives,
            goal,
            v_max_mps=job.v_max_mps,
            a_max_mps2=job.a_max_mps2,
            prefix_world_m=job.way_out_world_m[:-1],
        )
        clearance_m = trajectory_clearance_m(job.grid, timed.points_world_m)
        if not profile.verify_clearance or keeps_radius(clearance_m, job.robot_radius_m):
            break
    job.stage_ms["optimise"] = (time.perf_counter() - clock) * 1000
    if profile.verify_clearance and not keeps_radius(clearance_m, job.robot_radius_m):
        return None
    return PlannedPath(
        timed.points_world_m,
        timed.times_s,
        goal,
        profile.name,
        spline_world_m=samples[kept],
        spline_u=np.linspace(0.0, 1.0, len(samples))[kept],
        jerk_per_u3=np.linalg.norm(derivatives[3], axis=1),
        seconds_per_u=timed.seconds_per_u,
        min_clearance_m=clearance_m,
    )
