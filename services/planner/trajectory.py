"""What a planner profile produces from the A* path (profiles.py), and the checks every one
gets: the planned path with its timing, and its clearance from the map."""

from dataclasses import dataclass, field

import numpy as np

from liftnav.distance_field import keeps_radius
from liftnav.polyline import path_length_m, resample, trim_ends
from services.planner.grid import InflatedGrid
from services.planner.time_optimal import time_optimal_times_s

CLEARANCE_SPACING_M = 0.02  # the trajectory is checked against the map at least this densely
SEED_ONLY = "astar-seed"  # the profile that answers with the A* path (profiles.py), and every fallback


@dataclass(frozen=True)
class PathJob:
    """What a profile turns into a trajectory: the A* path between the ends planning.py chose."""

    grid: InflatedGrid
    way_out_world_m: np.ndarray  # (K, 3) flown before the planned path, ending where that starts
    skeleton_world_m: np.ndarray  # (M, 3) the A* path's points between the start and the goal
    goal_world_m: np.ndarray  # (3,)
    robot_radius_m: float
    inflation_m: float  # the cut-back at both ends (1.5 r)
    output_spacing_m: float  # of an A* path when it is the answer
    v_max_mps: float
    a_max_mps2: float
    deadline_s: float | None
    stage_ms: dict[str, float]  # each profile adds its stages' times


@dataclass
class PlannedPath:
    points_world_m: np.ndarray  # (N, 3): the whole trajectory, exact start to exact goal
    times_s: np.ndarray  # (N,)
    goal_world_m: np.ndarray  # (3,) the goal actually planned to
    planner: str  # the profile whose path this is
    fallback_reason: str | None = None  # why the configured profile's own path was not used
    spline_world_m: np.ndarray | None = None  # (M, 3) the optimised spline between the cut-back ends
    spline_u: np.ndarray | None = None  # (M,) their spline parameters
    jerk_per_u3: np.ndarray | None = None  # (M,) |d3p/du3| there, metres
    seconds_per_u: float = float("nan")  # the uniform-rate timing's T on the spline, for jerk (timing.py)
    stage_ms: dict[str, float] = field(default_factory=dict)
    search: str = ""  # how the A* path was found (planning.SEARCHES)
    min_clearance_m: float = float("nan")  # to the map's surfaces along the whole trajectory
    verified: bool = False  # min_clearance_m >= the robot radius

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])

    @property
    def spline_duration_s(self) -> float:
        return float(self.seconds_per_u * (self.spline_u[-1] - self.spline_u[0])) if self.spline_u is not None else 0.0

    def jerk_mps3(self, spline_duration_s: float | None = None) -> np.ndarray | None:
        """(M,) |jerk| along the spline under the time parameterisation, or run in spline_duration_s
        (no shorter than its own, so that v_max and a_max still hold)."""
        if self.spline_u is None:
            return None
        seconds_per_u = self.seconds_per_u
        if spline_duration_s is not None:
            if spline_duration_s < self.spline_duration_s - 1e-9:
                raise ValueError(f"{spline_duration_s} s is shorter than the spline's {self.spline_duration_s} s")
            seconds_per_u = spline_duration_s / (self.spline_u[-1] - self.spline_u[0])
        return self.jerk_per_u3 / seconds_per_u**3

    @property
    def path_length_m(self) -> float:
        """Path Len: the optimised spline's length (the whole path's for the A* seed)."""
        return path_length_m(self.points_world_m if self.spline_world_m is None else self.spline_world_m)

    @property
    def le_length_m(self) -> float:
        """LE-Len: the length including the straight end links."""
        return path_length_m(self.points_world_m)


def trajectory_clearance_m(grid: InflatedGrid, points_world_m: np.ndarray) -> float:
    """The least distance from the map's surfaces (obstacle cells, unknown ones included when the
    map treats them so) along the polyline, sampled every CLEARANCE_SPACING_M or closer."""
    return float(grid.surface_distance.sample(resample(points_world_m, CLEARANCE_SPACING_M))[0].min())


def seed_path(job: PathJob, planner: str, fallback_reason: str | None = None) -> PlannedPath:
    """The A* path from where the way out ends, the way out flown first, its ends cut back by
    the inflation radius and joined straight to the start and goal; where such a join would come
    closer than the robot radius to the map (it cuts a corner of the path), the path as searched
    (its links keep the radius: planning._joined and the grid's line of sight)."""
    start = job.way_out_world_m[-1]
    searched = np.vstack([start, job.skeleton_world_m, job.goal_world_m])
    joined = np.vstack([start, trim_ends(searched, job.inflation_m), job.goal_world_m])
    if not keeps_radius(trajectory_clearance_m(job.grid, joined), job.robot_radius_m):
        joined = searched
    points = np.vstack([job.way_out_world_m[:-1], resample(joined, job.output_spacing_m)])
    times = time_optimal_times_s(points, v_max_mps=job.v_max_mps, a_max_mps2=job.a_max_mps2)
    return PlannedPath(points, times, job.goal_world_m, planner, fallback_reason)
