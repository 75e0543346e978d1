"""Ground truth for `liftnav bench mission`, from the world's own mesh (never from the map the
robot built): where a robot of radius r fits, whether an object can be reached (Dijkstra over the
26-connected cells that keep 1.5 r), and the shortest path a mission could have flown between its
start and its end keeping a clearance: A* over the cells that keep it (from and to the nearest
such cell within ENDS_M of the ends), pulled taut by line of sight through them (the planner's
pruning), so no longer than the octile path, and near the continuous shortest."""

from dataclasses import dataclass

import numpy as np

from liftnav.messages import MapSlices
from liftnav.polyline import path_length_m
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.world import World, WorldObject
from services.planner.astar import astar
from services.planner.geodesic import geodesic_distance_m
from services.planner.grid import GridParams, InflatedGrid

CELL_M = 0.05
APPROACH_M = 0.6  # an object is reachable when a cell keeping 1.5 r lies this close to its box
ENDS_M = 0.1  # a mission's start or end closer to the mesh than the clearance is joined to a cell this near


@dataclass(frozen=True)
class GroundTruth:
    origin_world_m: np.ndarray  # corner of cell (0, 0, 0)
    cell_size_m: float
    distance_m: np.ndarray  # (nx, ny, nz) from each cell centre to the world's mesh

    def cell_of(self, point_world_m) -> tuple[int, int, int]:
        cell = np.floor((np.asarray(point_world_m) - self.origin_world_m) / self.cell_size_m).astype(int)
        return tuple(int(c) for c in np.clip(cell, 0, np.array(self.distance_m.shape) - 1))

    def centres(self, cells: np.ndarray) -> np.ndarray:
        return self.origin_world_m + (np.asarray(cells) + 0.5) * self.cell_size_m

    def path_m_from(self, start_world_m, clearance_m: float) -> np.ndarray:
        """Shortest free paths (cells keeping clearance_m from the mesh) from the start to every cell."""
        start = self.cell_of(start_world_m)
        return geodesic_distance_m(self.distance_m < clearance_m, start, self.cell_size_m)

    def shortest_m(self, start_world_m, end_world_m, clearance_m: float) -> float | None:
        """The length of the shortest path keeping clearance_m from the mesh, None when none."""
        # InflatedGrid blocks cells whose distance less the half diagonal is under the radius: add it back
        half_diagonal_m = self.cell_size_m * np.sqrt(3) / 2
        states = np.full(self.distance_m.shape, MapSlices.FREE, np.uint8)
        grid = InflatedGrid(states, self.distance_m + half_diagonal_m, self.origin_world_m, self.cell_size_m,
                            GridParams(robot_radius_m=clearance_m, inflation_factor=1.0))  # fmt: skip
        ends = [grid.nearest_free(self.cell_of(p), max_distance_m=ENDS_M) for p in (start_world_m, end_world_m)]
        cells = None if None in ends else astar(grid.blocked, *ends)
        if cells is None:
            return None
        taut = grid.prune_line_of_sight(grid.centres(cells))
        return path_length_m(np.vstack([start_world_m, taut[1:-1], end_world_m]))

    def reachable(self, paths_m: np.ndarray, target: WorldObject, *, z_band_world_m, clearance_m: float) -> bool:
        """Whether a cell keeping clearance_m within APPROACH_M of the object's box, at the heights
        explored, has a free path (paths_m: path_m_from's)."""
        lo, hi = target.aabb()
        cells = np.argwhere(np.isfinite(paths_m) & (self.distance_m >= clearance_m))
        centres = self.centres(cells)
        gap = np.linalg.norm(np.maximum(np.maximum(lo - centres, centres - hi), 0.0), axis=1)
        in_band = (centres[:, 2] >= z_band_world_m[0]) & (centres[:, 2] <= z_band_world_m[1])
        return bool(np.any((gap <= APPROACH_M) & in_band))


def ground_truth(world: World, cell_size_m: float = CELL_M) -> GroundTruth:
    lo, hi = world.bounds_m()
    shape = np.maximum(np.ceil((np.asarray(hi) - lo) / cell_size_m).astype(int), 1)
    axes = [np.asarray(lo)[a] + (np.arange(shape[a]) + 0.5) * cell_size_m for a in range(3)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    vertices, triangles, _ = world.mesh_arrays()
    distance = SurfaceDistance(vertices, triangles)(centres).reshape(tuple(shape))
    return GroundTruth(np.asarray(lo, float), cell_size_m, distance)
