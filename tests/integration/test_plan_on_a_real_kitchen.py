"""The planner on the map of a kitchen a real sensor recorded (7-Scenes redkitchen, every 10th of
its first 500 frames, mapped by the mapper's code): `fast` hands over verified splines between
free points of it, never its A* seed, and none longer than the per-sample sums' (`fast-sums`),
whose repulsion outweighs a short hop's length."""

import numpy as np
import pytest

from benchmarks.pipeline import perceive
from liftnav_tools.datasets import open_dataset
from liftnav_tools.datasets.extent import depth_extent_m
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlannerParams, plan_path
from services.planner.spline_optimizer import FAST
from tests.conftest import REAL_DATA

pytestmark = pytest.mark.integration
KITCHEN = REAL_DATA / "7scenes_redkitchen_seq01_500f"


class _EveryNth:
    """Every n-th frame of a dataset, its other attributes (intrinsics, levelling) its own."""

    def __init__(self, dataset, n: int) -> None:
        self.dataset, self.n = dataset, n

    def __len__(self) -> int:
        return len(self.dataset) // self.n

    def __getitem__(self, index: int):
        return self.dataset[index * self.n]

    def __getattr__(self, name: str):
        return getattr(self.dataset, name)


def test_fast_plans_verified_splines_no_longer_than_the_sums_on_a_real_kitchens_map():
    if not KITCHEN.is_dir():
        pytest.skip(f"the real recordings are not in {REAL_DATA}")
    frames = _EveryNth(open_dataset(KITCHEN), 10)
    mapped = perceive(KITCHEN, bounds_m=depth_extent_m(frames, 4.0), lift=False, dataset=frames).mapper.grid
    grid = InflatedGrid(mapped.states, mapped.distance_m, mapped.origin_m, mapped.cell_size_m, GridParams())
    grid.prepare_all(FAST.corridor_factor)
    sizes = np.bincount(grid.components.ravel())
    sizes[0] = 0
    free = grid.centres(np.argwhere(grid.components == sizes.argmax()))
    assert len(free) > 10_000  # the kitchen's floor space, mapped
    rng = np.random.default_rng(0)
    for _ in range(8):
        start, goal = free[rng.choice(len(free), 2, replace=False)]
        fast = plan_path(grid, start, goal, params=PlannerParams(profile="fast"))
        sums = plan_path(grid, start, goal, params=PlannerParams(profile="fast-sums"))
        assert fast.planner == "fast" and fast.verified and "guided by landmarks" in fast.search
        assert fast.le_length_m <= sums.le_length_m + 0.01
