"""The planning grid the mapper publishes: cell states UNKNOWN / FREE / OCCUPIED at planning
resolution (default 5 cm), derived from the TSDF and from carved free space.

A TSDF block spans a whole number of planning cells (0.2 m = 10 x 2 cm = 4 x 5 cm by default)
and the grid is aligned to blocks, so the cells of a changed block are recomputed from that
block alone: a cell is OCCUPIED when an observed voxel in it lies on or behind a surface
(sdf <= 0), FREE when observed voxels or carved rays say so, UNKNOWN otherwise.
"""

import numpy as np

from liftnav.messages import MapSlices


class PlanningGrid:
    def __init__(
        self, *, bounds_min_m, bounds_max_m, cell_size_m: float, tsdf_voxel_m: float, block_resolution: int
    ) -> None:
        block_m = tsdf_voxel_m * block_resolution
        cells_per_block = block_m / cell_size_m
        if abs(cells_per_block - round(cells_per_block)) > 1e-6:
            raise ValueError(f"a TSDF block ({block_m} m) must span a whole number of {cell_size_m} m cells")
        self.cells_per_block = int(round(cells_per_block))
        self.cell_size_m = cell_size_m
        self.block_resolution = block_resolution
        # Align the grid origin to the block lattice, outwards.
        self.origin_m = np.floor(np.asarray(bounds_min_m, float) / block_m) * block_m
        upper = np.ceil(np.asarray(bounds_max_m, float) / block_m) * block_m
        self.shape = tuple(int(n) for n in np.round((upper - self.origin_m) / cell_size_m))
        self._origin_blocks = np.round(self.origin_m / block_m).astype(np.int64)
        self.tsdf_occupied = np.zeros(self.shape, bool)
        self.tsdf_free = np.zeros(self.shape, bool)
        self.carved_free = np.zeros(self.shape, bool)
        # Fine voxel index within a block -> coarse cell index within the block.
        fine_to_coarse = np.floor(np.arange(block_resolution) * tsdf_voxel_m / cell_size_m + 1e-6).astype(int)
        self._reduce_starts = np.flatnonzero(np.diff(fine_to_coarse, prepend=-1))
        self._local_cells = np.indices((self.cells_per_block,) * 3).reshape(3, -1).T  # (c^3, 3) x, y, z

    def cell_index(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Integer cells (N, 3) of points, and the mask of those inside the grid."""
        cells = np.floor((points_world - self.origin_m) / self.cell_size_m).astype(np.int64)
        inside = np.all((cells >= 0) & (cells < self.shape), axis=1)
        return cells, inside

    def mark_free(self, points_world: np.ndarray) -> None:
        scaled = (points_world - self.origin_m.astype(points_world.dtype)) * points_world.dtype.type(
            1 / self.cell_size_m
        )
        cells = np.floor(scaled).astype(np.int32)
        inside = np.all((cells >= 0) & (cells < np.array(self.shape, np.int32)), axis=1)
        self.carved_free.reshape(-1)[np.ravel_multi_index(cells[inside].T, self.shape)] = True

    def _reduce(self, fine: np.ndarray) -> np.ndarray:
        """(n, R, R, R) bool [z, y, x] -> (n, c, c, c) bool [x, y, z]: any fine voxel in each cell."""
        coarse = fine.astype(np.uint8)
        for axis in (1, 2, 3):
            coarse = np.maximum.reduceat(coarse, self._reduce_starts, axis=axis)
        return coarse.transpose(0, 3, 2, 1).astype(bool)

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
        cells = cells[inside]
        index = (cells[:, 0], cells[:, 1], cells[:, 2])
        self.tsdf_occupied[index] = occupied.reshape(-1)[inside]
        self.tsdf_free[index] = free.reshape(-1)[inside]

    def states(self) -> np.ndarray:
        """(nx, ny, nz) uint8 MapSlices.UNKNOWN / FREE / OCCUPIED."""
        states = np.full(self.shape, MapSlices.UNKNOWN, np.uint8)
        states[self.tsdf_free | self.carved_free] = MapSlices.FREE
        states[self.tsdf_occupied] = MapSlices.OCCUPIED
        return states

    def known_box(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower (inclusive) and upper (exclusive) cell bounds of the known cells, padded by one."""
        known = states != MapSlices.UNKNOWN
        if not known.any():
            return None
        lo, hi = [], []
        for axis in range(3):
            other = tuple(a for a in range(3) if a != axis)
            present = np.flatnonzero(known.any(axis=other))
            lo.append(max(present[0] - 1, 0))
            hi.append(min(present[-1] + 2, self.shape[axis]))
        return np.array(lo), np.array(hi)
