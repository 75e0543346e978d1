"""The inflated occupancy grid planning runs on (paper III-B: inflation 1.5 x r_robot).

A cell is blocked when it lies within the inflation radius of an obstacle, by the mapper's
distance field (obstacles: occupied cells, and unknown ones when the mapper treats unknown space
as occupied). Since the surface can be anywhere inside an obstacle cell, distances are taken to
the cell's far corner (centre distance minus the half diagonal), so a free cell centre keeps the
full inflation radius from any surface.
"""

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
from scipy import ndimage

from liftnav.distance_field import SurfaceDistanceField, distance_to_obstacles_m
from liftnav.messages import MapSlices
from liftnav.robot_description import RobotDescription
from services.planner import astar
from services.planner.landmarks import Landmarks

_ROBOT = RobotDescription()


@dataclass(frozen=True)
class GridParams:
    robot_radius_m: float = _ROBOT.radius_m  # the robot description's (ROBOT_RADIUS_M)
    inflation_factor: float = 1.5

    @property
    def inflation_m(self) -> float:
        return self.inflation_factor * self.robot_radius_m


class InflatedGrid:
    def __init__(
        self,
        states: np.ndarray,
        distance_m: np.ndarray,
        origin_world_m: np.ndarray,
        cell_size_m: float,
        params: GridParams,
    ) -> None:
        """states and distance_m: (nx, ny, nz) MapSlices states and distances to the nearest obstacle cell centre."""
        self.origin_world_m = np.asarray(origin_world_m, float)
        self.cell_size_m = cell_size_m
        self.states = states  # the map's own (exploration's frontiers)
        self.shape = states.shape
        half_diagonal_m = cell_size_m * np.sqrt(3) / 2
        self.inflation_m = params.inflation_m  # free cells keep this from every surface
        self.blocked = distance_m - half_diagonal_m < params.inflation_m
        self.surface_distance = SurfaceDistanceField(distance_m, self.origin_world_m, cell_size_m)
        self._coarse: dict[int, np.ndarray] = {}
        self._landmarks: dict[int, Landmarks] = {}
        # The grid's border is treated as blocked: nothing is known beyond it.
        for axis in range(3):
            index = [slice(None)] * 3
            for end in (0, -1):
                index[axis] = end
                self.blocked[tuple(index)] = True

    @classmethod
    def from_states(
        cls,
        states: np.ndarray,
        origin_world_m,
        cell_size_m: float,
        params: GridParams,
        *,
        unknown_is_occupied: bool = True,
    ) -> "InflatedGrid":
        """Computes the distance field itself (for grids that come without one)."""
        obstacle = states == MapSlices.OCCUPIED
        if unknown_is_occupied:
            obstacle |= states == MapSlices.UNKNOWN
        distance_m = distance_to_obstacles_m(obstacle, cell_size_m, max_distance_m=2.0)
        return cls(states, distance_m, origin_world_m, cell_size_m, params)

    def cell_of(self, point_world: np.ndarray) -> tuple[int, int, int]:
        """The cell containing a point, clipped into the grid."""
        cell = np.floor((np.asarray(point_world) - self.origin_world_m) / self.cell_size_m).astype(int)
        return tuple(int(c) for c in np.clip(cell, 0, np.array(self.shape) - 1))

    def centres(self, cells: np.ndarray) -> np.ndarray:
        """World coordinates (N, 3) of cell centres (N, 3)."""
        return self.origin_world_m + (np.asarray(cells) + 0.5) * self.cell_size_m

    def nearest_free(self, cell: tuple[int, int, int], *, max_distance_m: float) -> tuple[int, int, int] | None:
        """The free cell nearest a cell (itself when free) within max_distance_m, else None."""
        if not self.blocked[cell]:
            return cell
        radius = int(np.ceil(max_distance_m / self.cell_size_m))
        lo = np.maximum(np.asarray(cell) - radius, 0)
        hi = np.minimum(np.asarray(cell) + radius + 1, self.shape)
        free = np.argwhere(~self.blocked[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]) + lo
        if len(free) == 0:
            return None
        nearest = free[np.argmin(((free - np.asarray(cell)) ** 2).sum(axis=1))]
        return tuple(int(c) for c in nearest)

    def prepare(self, coarse_factor: int = 0) -> bool:
        """One step of what queries would otherwise pay for on their first use of this grid:
        its connected regions, the search's work arrays (astar.reserve), its coarse grid
        (coarse_passable; a 30 x 20 m floor's 4x grid took 124 ms: its first query's), then one
        landmark of that grid's (landmarks.py) a call, which no query makes: searches use those
        made so far. Whether there is more to do."""
        _ = self.components
        astar.reserve(self.blocked.size)
        if not coarse_factor:
            return False
        if coarse_factor not in self._landmarks:
            self._landmarks[coarse_factor] = Landmarks(~self.coarse_passable(coarse_factor))
        landmarks = self._landmarks[coarse_factor]
        landmarks.add_one()
        return not landmarks.complete

    def prepare_all(self, coarse_factor: int = 0) -> None:
        """prepare() until nothing is left to do (benchmarks, tests: where no query waits)."""
        while self.prepare(coarse_factor):
            pass

    def coarse_landmarks_complete(self, factor: int) -> bool:
        landmarks = self._landmarks.get(factor)
        return landmarks is not None and landmarks.complete

    def coarse_landmarks(self, factor: int) -> np.ndarray | None:
        """The landmark distances made so far on the grid `factor` times coarser, or None."""
        landmarks = self._landmarks.get(factor)
        return None if landmarks is None else landmarks.distances

    @cached_property
    def components(self) -> np.ndarray:
        """Labels of the 26-connected free regions (0 where blocked), computed once per grid."""
        labels, _ = ndimage.label(~self.blocked, structure=np.ones((3, 3, 3), bool))
        return labels

    def coarse_passable(self, factor: int) -> np.ndarray:
        """Cells of the grid at `factor` times the cell size that hold at least one free cell
        (optimistic: every free path crosses only these, so a narrow doorway stays open; a path
        through them may not exist at full resolution). Computed once per grid and factor."""
        if factor not in self._coarse:
            self._coarse[factor] = ~_coarse_all(self.blocked, factor)
        return self._coarse[factor]

    def prune_line_of_sight(self, points_world_m: np.ndarray) -> np.ndarray:
        """The path without the waypoints a straight, free segment can skip (greedy from the
        start: from each kept point, the farthest later point in free line of sight)."""
        keep = _prune(self.blocked, self.origin_world_m, self.cell_size_m, np.ascontiguousarray(points_world_m))
        return points_world_m[keep]


def _coarse_all(mask: np.ndarray, factor: int) -> np.ndarray:
    """Whether all cells of each factor^3 block of a 3D mask are True (beyond its end: True)."""
    shape = -(-np.array(mask.shape) // factor)
    padded = np.ones(tuple(shape * factor), bool)
    padded[: mask.shape[0], : mask.shape[1], : mask.shape[2]] = mask
    return padded.reshape(shape[0], factor, shape[1], factor, shape[2], factor).all(axis=(1, 3, 5))


SEGMENT_STRIDE = 16  # samples a first pass skips: a blocked stretch (3 r wide at least) is longer than that


@numba.njit(cache=True)
def _segment_is_free(blocked, origin, cell_size_m, a, b):
    """Whether every sample of a->b every quarter cell lies in a free cell: every SEGMENT_STRIDE-th
    first, the rest after (the same answer; a long segment's blocked stretch is found in a sixteenth
    of the look-ups: pruning a floor's 35 m seed took up to 25 ms)."""
    length = np.sqrt(((b - a) ** 2).sum())
    n = max(2, int(np.ceil(length / (cell_size_m / 4))) + 1)
    for first in range(SEGMENT_STRIDE):
        for k in range(first, n, SEGMENT_STRIDE):
            t = k / (n - 1)
            cell = np.floor((a + t * (b - a) - origin) / cell_size_m)
            x, y, z = int(cell[0]), int(cell[1]), int(cell[2])
            if x < 0 or y < 0 or z < 0 or x >= blocked.shape[0] or y >= blocked.shape[1] or z >= blocked.shape[2]:
                return False
            if blocked[x, y, z]:
                return False
    return True


@numba.njit(cache=True)
def _prune(blocked, origin, cell_size_m, points):
    kept = [0]
    last = len(points) - 1
    while kept[-1] < last:
        i = kept[-1]
        j = last
        while j > i + 1 and not _segment_is_free(blocked, origin, cell_size_m, points[i], points[j]):
            j -= 1
        kept.append(j)
    return np.array(kept)
