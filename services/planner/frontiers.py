"""Frontiers for exploration: where a robot should go to look for what it has not seen.

A frontier cell is a FREE cell of the map with an UNKNOWN neighbour across a vertical face (x or
y: Yamauchi 1997's boundary, looked for sideways: what lies above or below the band a camera
pitched down never covers is no place to go), inside the band of heights the robot explores;
frontier cells are clustered 26-connected and a cluster of fewer than MIN_FRONTIER_CELLS is noise
(a pocket behind a chair leg). A cluster's viewpoint is the free cell of the inflated grid within
VIEW_M of one of its cells that the robot reaches by the shortest path (Dijkstra over the
26-connected free cells from the start, the path length in metres), leaving out cells within
VISITED_M of a viewpoint already looked around at: whatever stayed unknown from there cannot be
seen from there, and each visit rules out a ball, so an exploration ends; frontier cells within
BLIND_M of the robot or of a visited viewpoint are left out too (the camera's own blind spot:
below its field of view, nearer than its depth range). The frontiers are taken
nearest by path first (to PATH_BUCKET_M), the larger (the information gain: how much unknown
boundary one look-around can resolve) on a tie.
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from liftnav.messages import MapSlices
from services.planner.geodesic import geodesic_distance_m
from services.planner.grid import InflatedGrid

MIN_FRONTIER_CELLS = 30  # 0.075 m^2 of boundary at 5 cm cells
VIEW_M = 0.4  # a viewpoint lies this close to its frontier
VISITED_M = 0.5  # no viewpoint this close to one already visited
BLIND_M = 0.6  # frontier cells this close to the robot or a visited viewpoint are its camera's blind spot
PATH_BUCKET_M = 0.5  # paths this close in length tie, and the larger frontier goes first
_SIDE_FACES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])


@dataclass(frozen=True)
class Frontier:
    centroid_world_m: np.ndarray  # (3,)
    cells: int  # its size: the information gain
    viewpoint_world_m: np.ndarray  # (3,) where the robot looks around
    path_m: float  # the shortest free path to the viewpoint


def frontier_cells(states: np.ndarray, z_band_cells: tuple[int, int]) -> np.ndarray:
    """(nx, ny, nz) bool: FREE cells with an UNKNOWN x or y neighbour, z index within the band."""
    free, unknown = states == MapSlices.FREE, states == MapSlices.UNKNOWN
    padded = np.pad(unknown, 1)
    touches = np.zeros_like(free)
    nx, ny, nz = states.shape
    for dx, dy, dz in _SIDE_FACES:
        touches |= padded[1 + dx : 1 + dx + nx, 1 + dy : 1 + dy + ny, 1 + dz : 1 + dz + nz]
    frontier = free & touches
    lo, hi = max(z_band_cells[0], 0), min(z_band_cells[1], nz - 1)
    frontier[:, :, :lo] = False
    frontier[:, :, hi + 1 :] = False
    return frontier


def explored_m3(states: np.ndarray, cell_size_m: float) -> float:
    """The volume the map knows: free or occupied."""
    return float(np.count_nonzero(states != MapSlices.UNKNOWN)) * cell_size_m**3


def find_frontiers(
    grid: InflatedGrid,
    states: np.ndarray,
    start_cell: tuple[int, int, int],
    *,
    z_band_world_m: tuple[float, float],
    visited_world_m: np.ndarray,
) -> list[Frontier]:
    """The frontiers the robot can reach from start_cell, in the order to visit them."""
    z_lo, z_hi = (int(np.floor((z - grid.origin_world_m[2]) / grid.cell_size_m)) for z in z_band_world_m)
    frontier = frontier_cells(states, (z_lo, z_hi))
    looked_from = np.vstack([grid.centres(np.asarray(start_cell)), np.asarray(visited_world_m).reshape(-1, 3)])
    _clear_near(frontier, grid, looked_from, BLIND_M)
    labels, count = ndimage.label(frontier, structure=np.ones((3, 3, 3), bool))
    if count == 0:
        return []
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    path_m = geodesic_distance_m(grid.blocked, start_cell, grid.cell_size_m)
    # Each reachable cell's nearest frontier cell (and so its cluster), within VIEW_M.
    to_frontier, nearest = ndimage.distance_transform_edt(~frontier, return_indices=True)
    candidates = np.isfinite(path_m) & (to_frontier * grid.cell_size_m <= VIEW_M)
    cells = np.argwhere(candidates)
    if len(visited_world_m):
        centres = grid.centres(cells)
        gap = np.linalg.norm(centres[:, None, :] - np.asarray(visited_world_m)[None], axis=2).min(axis=1)
        cells = cells[gap > VISITED_M]
    cluster = labels[tuple(nearest[:, cells[:, 0], cells[:, 1], cells[:, 2]])]
    frontiers = []
    for label in np.unique(cluster):
        if sizes[label] < MIN_FRONTIER_CELLS:
            continue
        mine = cells[cluster == label]
        distances = path_m[mine[:, 0], mine[:, 1], mine[:, 2]]
        best = int(np.argmin(distances))
        members = np.argwhere(labels == label)
        frontiers.append(
            Frontier(
                centroid_world_m=grid.centres(members).mean(axis=0),
                cells=int(sizes[label]),
                viewpoint_world_m=grid.centres(mine[best]),
                path_m=float(distances[best]),
            )
        )
    frontiers.sort(key=lambda f: (round(f.path_m / PATH_BUCKET_M), -f.cells))
    return frontiers


def _clear_near(mask: np.ndarray, grid: InflatedGrid, points_world_m: np.ndarray, radius_m: float) -> None:
    """Sets mask False within radius_m of each point (in place)."""
    reach = int(np.ceil(radius_m / grid.cell_size_m))
    for point in points_world_m:
        centre = np.asarray(grid.cell_of(point))
        lo, hi = np.maximum(centre - reach, 0), np.minimum(centre + reach + 1, mask.shape)
        window = mask[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        cells = np.argwhere(window) + lo
        near = np.linalg.norm(grid.centres(cells) - point, axis=1) <= radius_m
        window[tuple((cells[near] - lo).T)] = False
