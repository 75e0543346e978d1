"""The planner benchmark's queries (docs/architecture.md "Evaluation", paper IV).

Scenario A: fixed-seed start/goal pairs in free space — free in the mapped grid (reachable from
each other) and at least 0.3 m from the GT surface — at least 2 m apart, at least half of them
without line of sight (the straight segment comes closer than r to the GT surface).
Scenario B: semantic targets from the lifted registry (never the GT), each from a fixed-seed
start at least 1.5 m from the object's box, in `approach` and `centroid` goal modes.
Scenario C, "from where the robot stands": as a REST user gets them, from the last pose of the
mapping run (inside whatever the camera left unseen around it): the Scenario A goals and the
approach point of every lifted object.
"""

from dataclasses import dataclass

import numpy as np

from liftnav.geometry import point_to_aabb_distance
from liftnav_tools.evaluation import SurfaceDistance
from services.planner.grid import InflatedGrid
from services.planner.planning import PlannedPath

MIN_START_CLEARANCE_M = 0.3
MIN_PAIR_DISTANCE_M = 2.0
MIN_TARGET_DISTANCE_M = 1.5


@dataclass(frozen=True)
class Query:
    scenario: str  # "A", "B" or "C"
    goal_mode: str  # "position" (A), "approach" or "centroid" (B)
    start_world_m: np.ndarray
    goal_world_m: np.ndarray
    goal_box_world_m: tuple[np.ndarray, np.ndarray] | None = None
    target: str = ""  # B: "label #id" of the lifted instance
    line_of_sight: bool = False


def free_points(grid: InflatedGrid, surface: SurfaceDistance, height_range_m: tuple[float, float]) -> np.ndarray:
    """Centres of free cells in the grid's largest connected free region, at least
    MIN_START_CLEARANCE_M from the GT surface, within the height range."""
    labels = grid.components
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == int(sizes.argmax()))
    points = grid.centres(cells)
    points = points[(points[:, 2] >= height_range_m[0]) & (points[:, 2] <= height_range_m[1])]
    return points[surface(points) >= MIN_START_CLEARANCE_M]


def has_line_of_sight(a: np.ndarray, b: np.ndarray, surface: SurfaceDistance, robot_radius_m: float) -> bool:
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / 0.01)) + 1)
    return bool(surface(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)).min() >= robot_radius_m)


def scenario_a(points: np.ndarray, surface: SurfaceDistance, *, n_pairs: int, seed: int, robot_radius_m: float,
               min_distance_m: float = MIN_PAIR_DISTANCE_M):  # fmt: skip
    """n_pairs queries at least min_distance_m apart, at least half of them (when the world has
    such pairs) without line of sight."""
    rng = np.random.default_rng(seed)
    blocked, clear = [], []
    for _ in range(4000):
        if len(blocked) >= n_pairs and len(clear) >= n_pairs // 2:
            break
        a, b = points[rng.choice(len(points), 2, replace=False)]
        if np.linalg.norm(a - b) < min_distance_m:
            continue
        sight = has_line_of_sight(a, b, surface, robot_radius_m)
        (clear if sight else blocked).append(Query("A", "position", a, b, line_of_sight=sight))
    n_blocked = min(len(blocked), max(n_pairs - len(clear), (n_pairs + 1) // 2))
    return blocked[:n_blocked] + clear[: n_pairs - n_blocked]


def scenario_b(points: np.ndarray, instances, *, seed: int) -> list[Query]:
    """Two queries (approach, centroid) per lifted instance, from a start at least
    MIN_TARGET_DISTANCE_M from its box."""
    rng = np.random.default_rng(seed)
    queries = []
    for instance in instances:
        box = (np.asarray(instance.aabb_min_world_m, float), np.asarray(instance.aabb_max_world_m, float))
        far = points[point_to_aabb_distance(points, *box) >= MIN_TARGET_DISTANCE_M]
        if len(far) == 0:
            continue
        start = far[rng.integers(len(far))]
        centroid = np.asarray(instance.centroid_world_m, float)
        name = f"{instance.label} #{instance.id}"
        queries.append(Query("B", "approach", start, centroid, box, name))
        queries.append(Query("B", "centroid", start, centroid, None, name))
    return queries


def scenario_c(start_world_m: np.ndarray, pairs: list[Query], instances) -> list[Query]:
    """From the robot's last pose: every Scenario A goal (position), every lifted instance (approach)."""
    start = np.asarray(start_world_m, float)
    queries = [Query("C", "position", start, pair.goal_world_m) for pair in pairs]
    for instance in instances:
        box = (np.asarray(instance.aabb_min_world_m, float), np.asarray(instance.aabb_max_world_m, float))
        centroid = np.asarray(instance.centroid_world_m, float)
        queries.append(Query("C", "approach", start, centroid, box, f"{instance.label} #{instance.id}"))
    return queries


@dataclass
class Outcome:
    world: str
    profile: str
    query: Query
    query_index: int
    times_s: list[float]  # one per repeat
    path: PlannedPath | None
    reason: str = ""
    clearance_m: float = float("nan")  # min distance of the trajectory (every 1 cm) to the GT surface
    avg_jerk: float = float("nan")
    max_jerk: float = float("nan")
