"""The inflated occupancy grid planning runs on (paper III-B: inflation 1.5 x r_robot).

A cell is blocked when it lies within the inflation radius of an obstacle, by the mapper's
distance field (obstacles: occupied cells, and unknown ones when the mapper treats unknown space
as occupied). Since the surface can be anywhere inside an obstacle cell, distances are taken to
the cell's far corner (centre distance minus the half diagonal), so a free cell centre keeps the
full inflation radius from any surface.
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import ndimage

from liftnav.distance_field import distance_to_obstacles_m
from liftnav.messages import MapSlices
from services.planner.costs import SurfaceDistanceField


@dataclass(frozen=True)
class GridParams:
    robot_radius_m: float = 0.1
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
        self.shape = states.shape
        half_diagonal_m = cell_size_m * np.sqrt(3) / 2
        self.blocked = distance_m - half_diagonal_m < params.inflation_m
        self.surface_distance = SurfaceDistanceField(distance_m, self.origin_world_m, cell_size_m)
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

    @cached_property
    def _nearest_free(self) -> np.ndarray:
        return ndimage.distance_transform_edt(self.blocked, return_distances=False, return_indices=True)

    def nearest_free(self, cell: tuple[int, int, int]) -> tuple[int, int, int] | None:
        if not self.blocked[cell]:
            return cell
        nearest = tuple(int(self._nearest_free[a][cell]) for a in range(3))
        return None if self.blocked[nearest] else nearest

    @cached_property
    def _components(self) -> np.ndarray:
        labels, _ = ndimage.label(~self.blocked, structure=np.ones((3, 3, 3), bool))
        return labels

    def reachable_from(self, cell: tuple[int, int, int]) -> np.ndarray:
        """(M, 3) free cells connected (26-neighbourhood) to a free cell."""
        return np.argwhere(self._components == self._components[cell])

    def segment_is_free(self, a_world: np.ndarray, b_world: np.ndarray) -> bool:
        """True when every point of the segment, sampled at a quarter cell, lies in a free cell."""
        length = float(np.linalg.norm(b_world - a_world))
        n = max(2, int(np.ceil(length / (self.cell_size_m / 4))) + 1)
        points = a_world + np.linspace(0.0, 1.0, n)[:, None] * (b_world - a_world)
        cells = np.floor((points - self.origin_world_m) / self.cell_size_m).astype(int)
        if np.any(cells < 0) or np.any(cells >= self.shape):
            return False
        return not self.blocked[cells[:, 0], cells[:, 1], cells[:, 2]].any()
