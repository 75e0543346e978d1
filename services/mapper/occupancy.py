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

from liftnav.compiled import numba
from liftnav.distance_field import mask_extent, update_distance_field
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
        # The planning cell (along one axis, within its block) of each fine voxel of a block.
        self._fine_to_coarse = np.floor(np.arange(block_resolution) * tsdf_voxel_m / cell_size_m + 1e-6).astype(
            np.int64
        )

    def _touch(self, cells: np.ndarray) -> None:
        if len(cells):
            self._touch_box(cells.min(axis=0), cells.max(axis=0) + 1)

    def _touch_box(self, lo: np.ndarray, hi: np.ndarray) -> None:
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
        # and every distance-field update with it (a floor's 19.5 M cells)
        self._touch(np.column_stack(np.unravel_index(flat_cells, self.shape)))

    def mark_cells_free(self, cells: np.ndarray) -> None:
        """Marks cells ((N, 3) ints inside the grid) free: the robot's body volume (body_space.py)."""
        if len(cells) == 0:
            return
        self.carved_free[cells[:, 0], cells[:, 1], cells[:, 2]] = True
        self._touch(cells)

    def update_blocks(self, block_keys: np.ndarray, sdf_m: np.ndarray, weight: np.ndarray) -> None:
        """Recomputes the TSDF-derived state of every cell of the given blocks."""
        if len(block_keys) == 0:
            return
        beyond, lo, hi = _fold_blocks(
            np.ascontiguousarray(block_keys, np.int64) - self._origin_blocks,
            np.ascontiguousarray(sdf_m, np.float32),
            np.ascontiguousarray(weight, np.float32),
            self.cells_per_block,
            self._fine_to_coarse,
            self.tsdf_occupied,
            self.tsdf_free,
        )
        self.blocks_beyond_bounds += int(beyond)
        if np.all(hi > lo):
            self._touch_box(lo, hi)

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
        known = mask_extent(states != MapSlices.UNKNOWN)  # cells never return to unknown
        if known is not None:
            known_lo, known_hi = lo + known[0], lo + known[1]
            if self._known is not None:
                known_lo, known_hi = np.minimum(known_lo, self._known[0]), np.maximum(known_hi, self._known[1])
            self._known = (known_lo, known_hi)
        return lo, hi

    def refresh(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Recomputes states and distances around the cells changed since the last call; returns
        the box of cells whose states or distances changed, or None when nothing was touched."""
        changed = self.refresh_states()
        if changed is None:
            return None
        return update_distance_field(
            self.distance_m,
            self.obstacles_in,
            *changed,
            cell_size_m=self.cell_size_m,
            max_distance_m=self.max_distance_m,
        )

    def obstacles_in(self, box) -> np.ndarray:
        """The obstacle mask (a new array) of a box of cells, given as a tuple of slices."""
        states = self.states[box]
        obstacle = states == MapSlices.OCCUPIED
        if self.unknown_is_occupied:
            obstacle |= states == MapSlices.UNKNOWN
        return obstacle

    def restore_known_box(self) -> None:
        """Recomputes the known box from the states (after loading them from a snapshot)."""
        self._known = mask_extent(self.states != MapSlices.UNKNOWN)

    def known_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Lower (inclusive) and upper (exclusive) cell bounds of the known cells, padded by one."""
        if self._known is None:
            return None
        return np.maximum(self._known[0] - 1, 0), np.minimum(self._known[1] + 1, self.shape)


def warm_up() -> None:
    """Compiles (or loads from numba's cache) the grid's kernels, so that the first map update
    does not pay for it (a second and more when the cache is cold)."""
    grid = PlanningGrid(
        bounds_min_m=(0, 0, 0), bounds_max_m=(0.2, 0.2, 0.2), cell_size_m=0.05, tsdf_voxel_m=0.02, block_resolution=10
    )
    grid.update_blocks(
        np.zeros((1, 3), np.int64), np.full((1, 10, 10, 10), -0.01, np.float32), np.ones((1, 10, 10, 10), np.float32)
    )
    grid.refresh()


@numba.njit(cache=True)
def _fold_blocks(blocks, sdf_m, weight, cells_per_block, fine_to_coarse, occupied, free):
    """Writes the occupied / free flags of every cell of the blocks (keys relative to the grid's
    first block; voxels [z, y, x]): a cell is occupied when an observed voxel in it has sdf <= 0,
    free when one has sdf > 0. Returns (blocks partly outside the grid, lo, hi of the cells written)."""
    c = cells_per_block
    r = sdf_m.shape[1]
    shape = occupied.shape
    block_occupied = np.zeros((c, c, c), np.bool_)
    block_free = np.zeros((c, c, c), np.bool_)
    lo = np.array([shape[0], shape[1], shape[2]], np.int64)
    hi = np.zeros(3, np.int64)
    beyond = 0
    for b in range(len(blocks)):
        block_occupied[:] = False
        block_free[:] = False
        for z in range(r):
            for y in range(r):
                for x in range(r):
                    if weight[b, z, y, x] > 0:
                        if sdf_m[b, z, y, x] <= 0:
                            block_occupied[fine_to_coarse[x], fine_to_coarse[y], fine_to_coarse[z]] = True
                        else:
                            block_free[fine_to_coarse[x], fine_to_coarse[y], fine_to_coarse[z]] = True
        inside = True
        for i in range(c):
            gx = blocks[b, 0] * c + i
            for j in range(c):
                gy = blocks[b, 1] * c + j
                for k in range(c):
                    gz = blocks[b, 2] * c + k
                    if gx < 0 or gy < 0 or gz < 0 or gx >= shape[0] or gy >= shape[1] or gz >= shape[2]:
                        inside = False
                        continue
                    occupied[gx, gy, gz] = block_occupied[i, j, k]
                    free[gx, gy, gz] = block_free[i, j, k]
                    lo[0], lo[1], lo[2] = min(lo[0], gx), min(lo[1], gy), min(lo[2], gz)
                    hi[0], hi[1], hi[2] = max(hi[0], gx + 1), max(hi[1], gy + 1), max(hi[2], gz + 1)
        if not inside:
            beyond += 1
    return beyond, lo, hi
