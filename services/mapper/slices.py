"""The planning grid as MapSlices messages: cropped to its known part, and which z-slices of it
changed since the last publication."""

import time
from typing import NamedTuple

import numpy as np

from liftnav.messages import ArrayBlob, MapSlices
from services.mapper.occupancy import PlanningGrid


class GridCrop(NamedTuple):
    """The known part of the planning grid: its first cell, states and distances (uint16 mm)."""

    lo_cells: np.ndarray  # (3,) index of its first cell in the whole grid
    states: np.ndarray  # (nx, ny, nz) uint8
    distance_mm: np.ndarray  # (nx, ny, nz) uint16


def crop_known(grid: PlanningGrid) -> GridCrop | None:
    """The box of cells the mapper has seen; None before the first frame."""
    box = grid.known_box()
    if box is None:
        return None
    lo, hi = box
    index = tuple(slice(a, b) for a, b in zip(lo, hi))
    return GridCrop(lo, grid.states[index], np.round(grid.distance_m[index] * 1000).astype(np.uint16))


def map_slices_message(
    grid: PlanningGrid, crop: GridCrop, z_indices: list[int], *, robot_id: str, map_version: int, full: bool
) -> MapSlices:
    """The crop's z-slices `z_indices` as a message (zlib-compressed arrays)."""

    def slices_of(layer):
        return ArrayBlob.from_array(np.ascontiguousarray(np.moveaxis(layer[:, :, z_indices], 2, 0)), compress=True)

    return MapSlices(
        robot_id=robot_id,
        map_version=map_version,
        stamp_ns=time.time_ns(),
        origin_world_m=tuple(grid.origin_m + crop.lo_cells * grid.cell_size_m),
        cell_size_m=grid.cell_size_m,
        shape_xyz=crop.states.shape,
        full=full,
        z_indices=z_indices,
        slices=slices_of(crop.states),
        distance_mm=slices_of(crop.distance_mm),
        max_distance_m=grid.max_distance_m,
        unknown_is_occupied=grid.unknown_is_occupied,
    )


class SliceTracker:
    def __init__(self) -> None:
        self._origin_cells: np.ndarray | None = None
        self._last: tuple[np.ndarray, ...] | None = None

    def changed(self, origin_cells: np.ndarray, *layers: np.ndarray) -> tuple[bool, list[int]]:
        """(full, z indices to send): everything when the crop's geometry moved, else the z-slices
        in which any layer (states, distances) differs."""
        shape = layers[0].shape
        if self._last is None or self._last[0].shape != shape or not np.array_equal(origin_cells, self._origin_cells):
            return True, list(range(shape[2]))
        differs = np.zeros(shape[2], bool)
        for old, new in zip(self._last, layers):
            differs |= np.any(old != new, axis=(0, 1))
        return False, np.flatnonzero(differs).tolist()

    def commit(self, origin_cells: np.ndarray, *layers: np.ndarray) -> None:
        self._origin_cells, self._last = origin_cells.copy(), tuple(layer.copy() for layer in layers)
