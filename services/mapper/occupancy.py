"""The planning grid the mapper publishes: cell states UNKNOWN / FREE / OCCUPIED at planning
resolution (default 5 cm) and the Euclidean distance to the nearest obstacle, derived from the
TSDF and from carved free space, and kept up to date only where frames changed it.

A TSDF block spans a whole number of planning cells (0.2 m = 10 x 2 cm = 4 x 5 cm by default)
and the grid is aligned to blocks, so the cells of a changed block are recomputed from that
block alone: a cell is OCCUPIED when an observed voxel in it lies on or behind a surface
(sdf <= 0), FREE when observed voxels or carved rays say so, UNKNOWN otherwise. Obstacles for
the distance field are the occupied cells, and the unknown ones when `unknown_is_occupied`.
"""

import threading

import numpy as np

from liftnav.distance_field import update_distance_field
from liftnav.messages import MapSlices


class PlanningGrid:
    def __init__(
        self,
        *,
        bounds_min_m,
        bounds_max_m,
        cell_size_m: float,
        tsdf_voxel_m: float,
        block_resolution: int,
        unknown_is_occupied: bool = True,
        max_distance_m: float = 2.0,
    ) -> None:
        block_m = tsdf_voxel_m * block_resolution
        cells_per_block = block_m / cell_size_m
        if abs(cells_per_block - round(cells_per_block)) > 1e-6:
            raise ValueError(f"a TSDF block ({block_m} m) must span a whole number of {cell_size_m} m cells")
        self.cells_per_block = round(cells_per_block)
        self.cell_size_m = cell_size_m
        self.unknown_is_occupied = unknown_is_occupied
        self.max_distance_m = max_distance_m
        # Align the grid origin to the block lattice, outwards.
        self.origin_m = np.floor(np.asarray(bounds_min_m, float) / block_m) * block_m
        upper = np.ceil(np.asarray(bounds_max_m, float) / block_m) * block_m
        self.shape = tuple(int(n) for n in np.round((upper - self.origin_m) / cell_size_m))
        self._origin_blocks = np.round(self.origin_m / block_m).astype(np.int64)
        self.tsdf_occupied = np.zeros(self.shape, bool)
        self.tsdf_free = np.zeros(self.shape, bool)
        self.carved_free = np.zeros(self.shape, bool)
        self.states = np.full(self.shape, MapSlices.UNKNOWN, np.uint8)
        self.distance_m = np.full(self.shape, 0.0 if unknown_is_occupied else max_distance_m, np.float32)
        self.blocks_beyond_bounds = 0  # fused TSDF blocks (partly) outside the grid: the map is cut there
        self._dirty: tuple[np.ndarray, np.ndarray] | None = None
        self._dirty_lock = threading.Lock()
        self._known: tuple[np.ndarray, np.ndarray] | None = None
        # The run of fine voxels (start, stop) within a block that falls in each coarse cell.
        fine_to_coarse = np.floor(np.arange(block_resolution) * tsdf_voxel_m / cell_size_m + 1e-6).astype(int)
        self._runs = [
            (int(np.flatnonzero(fine_to_coarse == c)[0]), int(np.flatnonzero(fine_to_coarse == c)[-1]) + 1)
            for c in range(self.cells_per_block)
        ]
        self._local_cells = np.indices((self.cells_per_block,) * 3).reshape(3, -1).T  # (c^3, 3) x, y, z

    def _touch(self, cells: np.ndarray) -> None:
        if len(cells) == 0:
            return
        lo, hi = cells.min(axis=0), cells.max(axis=0) + 1
        with self._dirty_lock:
            if self._dirty is not None:
                lo, hi = np.minimum(lo, self._dirty[0]), np.maximum(hi, self._dirty[1])
            self._dirty = (lo, hi)

    def cell_index(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer cells (N, 3) of points, and the mask of those inside the grid."""
        cells = np.floor((points_world - self.origin_m) / self.cell_size_m).astype(np.int64)
        inside = np.all((cells >= 0) & (cells < self.shape), axis=1)
        return cells, inside

    def mark_free(self, flat_cells: np.ndarray) -> None:
        """Marks cells (flat indices) seen free by carved rays."""
        if len(flat_cells) == 0:
            return
        self.carved_free.reshape(-1)[flat_cells] = True
        # the exact box of what changed: the x range alone would span the whole y and z of the map,
        # and every distance-field update with it (a floor's 19.5 M cells, issue 18)
        self._touch(np.column_stack(np.unravel_index(flat_cells, self.shape)))

    def mark_cells_free(self, cells: np.ndarray) -> None:
        """Marks cells ((N, 3) ints inside the grid) free: the robot's body volume (body_space.py)."""
        if len(cells) == 0:
            return
        self.carved_free[cells[:, 0], cells[:, 1], cells[:, 2]] = True
        self._touch(cells)

    def _reduce(self, fine: np.ndarray) -> np.ndarray:
        """(n, R, R, R) bool [z, y, x] -> (n, c, c, c) bool [x, y, z]: any fine voxel in each cell."""
        coarse = fine
        for axis in (1, 2, 3):  # outer axes first: their slices are contiguous, the array shrinks
            index = [slice(None)] * 4
            parts = []
            for start, stop in self._runs:
                index[axis] = slice(start, stop)
                parts.append(np.logical_or.reduce(coarse[tuple(index)], axis=axis))
            coarse = np.stack(parts, axis=axis)
        return coarse.transpose(0, 3, 2, 1)

    def update_blocks(self, block_keys: np.ndarray, sdf_m: np.ndarray, weight: np.ndarray) -> None:
        """Recomputes the TSDF-derived state of every cell of the given blocks."""
        if len(block_keys) == 0:
            return
        observed = weight > 0
        occupied = self._reduce(observed & (sdf_m <= 0))
        free = self._reduce(observed & (sdf_m > 0))
        base = (block_keys.astype(np.int64) - self._origin_blocks) * self.cells_per_block  # (n, 3)
        cells = (base[:, None, :] + self._local_cells[None, :, :]).reshape(-1, 3)
        inside = np.all((cells >= 0) & (cells < self.shape), axis=1)
        if not inside.all():
            self.blocks_beyond_bounds += int(np.count_nonzero(~inside.reshape(len(block_keys), -1).all(axis=1)))
        cells = cells[inside]
        index = (cells[:, 0], cells[:, 1], cells[:, 2])
        self.tsdf_occupied[index] = occupied.reshape(-1)[inside]
        self.tsdf_free[index] = free.reshape(-1)[inside]
        self._touch(cells)

    def refresh_states(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Recomputes the states of the cells changed since the last call; returns their box (for
        the distance field to follow), or None when nothing changed."""
        with self._dirty_lock:
            if self._dirty is None:
                return None
            (lo, hi), self._dirty = self._dirty, None
        box = tuple(slice(a, b) for a, b in zip(lo, hi))
        states = np.full(self.states[box].shape, MapSlices.UNKNOWN, np.uint8)
        states[self.tsdf_free[box] | self.carved_free[box]] = MapSlices.FREE
        states[self.tsdf_occupied[box]] = MapSlices.OCCUPIED
        self.states[box] = states
        known = np.argwhere(states != MapSlices.UNKNOWN)  # cells never return to unknown
        if len(known):
            known_lo, known_hi = lo + known.min(axis=0), lo + known.max(axis=0) + 1
            if self._known is not None:
                known_lo, known_hi = np.minimum(known_lo, self._known[0]), np.maximum(known_hi, self._known[1])
            self._known = (known_lo, known_hi)
        return lo, hi

    def refresh(self) -> bool:
        """Recomputes states and distances around the cells changed since the last call."""
        changed = self.refresh_states()
        if changed is None:
            return False
        update_distance_field(
            self.distance_m,
            self.obstacles_in,
            *changed,
            cell_size_m=self.cell_size_m,
            max_distance_m=self.max_distance_m,
        )
        return True

    def obstacles_in(self, box) -> np.ndarray:
        """The obstacle mask (a new array) of a box of cells, given as a tuple of slices."""
        states = self.states[box]
        obstacle = states == MapSlices.OCCUPIED
        if self.unknown_is_occupied:
            obstacle |= states == MapSlices.UNKNOWN
        return obstacle

    def restore_known_box(self) -> None:
        """Recomputes the known box from the states (after loading them from a snapshot)."""
        known = np.argwhere(self.states != MapSlices.UNKNOWN)
        self._known = None if len(known) == 0 else (known.min(axis=0), known.max(axis=0) + 1)

    def known_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower (inclusive) and upper (exclusive) cell bounds of the known cells, padded by one."""
        if self._known is None:
            return None
        return np.maximum(self._known[0] - 1, 0), np.minimum(self._known[1] + 1, self.shape)
