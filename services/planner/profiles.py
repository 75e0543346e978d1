"""Planner profiles by name (PLANNER_PROFILE): how planning.py searches, and what it makes of
the A* path. `fast` and `paper` are SplineProfiles (spline_optimizer.py) whose optimisers are
modules of their own (L-BFGS on the compiled cost, lbfgs.py; Adam on torch autograd, adam.py);
`astar-seed` answers with the A* path itself (trajectory.seed_path)."""

from dataclasses import dataclass
from typing import Protocol

from services.planner.spline_optimizer import FAST, FAST_SUMS, PAPER
from services.planner.trajectory import SEED_ONLY, PathJob, PlannedPath, seed_path


class PlannerProfile(Protocol):
    name: str
    start_escape: bool  # a start in the inflation layer leaves it keeping r (escape.py), or is projected
    astar_heuristic_weight: float
    corridor_factor: int  # >0: A* guided by landmarks on a grid this much coarser, or in its corridor (planning.py)
    prune_seed: bool  # line-of-sight pruning of the A* path before path()

    def path(self, job: PathJob) -> PlannedPath:
        """The trajectory from the A* path (job.skeleton_world_m), timed, its clearance not yet
        checked unless min_clearance_m is set."""


@dataclass(frozen=True)
class SeedOnlyProfile:
    """The A* path pruned by line of sight, not optimised."""

    name: str = SEED_ONLY
    start_escape: bool = True
    astar_heuristic_weight: float = 1.0
    corridor_factor: int = 0
    prune_seed: bool = True

    def path(self, job: PathJob) -> PlannedPath:
        return seed_path(job, self.name)


PROFILES: dict[str, PlannerProfile] = {p.name: p for p in (FAST, FAST_SUMS, PAPER, SeedOnlyProfile())}


def profile_named(name: str) -> PlannerProfile:
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown planner profile {name!r}; profiles: {', '.join(PROFILES)}") from None
