"""The planning grid as MapSlices messages, cropped to its known part: the whole crop for late
joiners and after its geometry changed in a way followers cannot follow, else a patch of the cells
that changed since the last publication (whole z-slices of a floor were sent, and
compared against a copy of the floor, for every change).

A follower grows its map when the crop grows (liftnav/map_grid.py): the cells the crop gains were
outside the known part, so UNKNOWN, at distance 0 when unknown space is an obstacle. When it is
not, their distances may have changed unseen, and the whole crop is sent instead."""

import time

import numpy as np

from liftnav.compiled import numba
from liftnav.messages import ArrayBlob, MapSlices
from services.mapper.occupancy import PlanningGrid

Box = tuple[np.ndarray, np.ndarray]  # lower (inclusive) and upper (exclusive) cells of the grid


def union(a: Box | None, b: Box | None) -> Box | None:
    if a is None or b is None:
        return a if b is None else b
    return np.minimum(a[0], b[0]), np.maximum(a[1], b[1])


def map_slices_message(
    grid: PlanningGrid,
    crop: Box,
    patch: Box,
    *,
    robot_id: str,
    map_version: int,
    full: bool,
    frames_through_stamp_ns: int = 0,
) -> MapSlices:
    """The message for the map cropped to `crop` carrying the cells of `patch` (inside the crop;
    the whole crop when `full`), compressed."""
    crop_lo, crop_hi = crop
    lo, hi = patch
    index = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))

    def slices_of(z_first):
        return ArrayBlob.from_array(z_first, compress=True)

    return MapSlices(
        robot_id=robot_id,
        map_version=map_version,
        stamp_ns=time.time_ns(),
        frames_through_stamp_ns=frames_through_stamp_ns,
        origin_world_m=tuple(grid.origin_m + crop_lo * grid.cell_size_m),
        cell_size_m=grid.cell_size_m,
        shape_xyz=tuple(int(n) for n in crop_hi - crop_lo),
        full=full,
        z_indices=list(range(int(lo[2] - crop_lo[2]), int(hi[2] - crop_lo[2]))),
        patch_xy_lo_cells=(int(lo[0] - crop_lo[0]), int(lo[1] - crop_lo[1])),
        slices=slices_of(_z_first(grid.states[index])),
        distance_mm=slices_of(_z_first_mm(grid.distance_m[index])),
        max_distance_m=grid.max_distance_m,
        unknown_is_occupied=grid.unknown_is_occupied,
    )


class PatchTracker:
    """What the followers hold: the crop last published, and the cells changed since."""

    def __init__(self) -> None:
        self.published_crop: Box | None = None
        self.unpublished: Box | None = None

    def changed(self, region: Box) -> None:
        self.unpublished = union(self.unpublished, region)

    def next_patch(self, grid: PlanningGrid) -> tuple[Box, Box, bool] | None:
        """(crop, patch, full) to publish now, or None when nothing changed in the known part."""
        crop = grid.known_box()
        if crop is None or self.unpublished is None:
            return None
        old = self.published_crop
        grows = old is not None and bool(np.all(crop[0] <= old[0]) and np.all(crop[1] >= old[1]))
        if old is None or not grows or (not grid.unknown_is_occupied and not _same(old, crop)):
            return crop, crop, True
        lo, hi = np.maximum(self.unpublished[0], crop[0]), np.minimum(self.unpublished[1], crop[1])
        if np.any(hi <= lo):
            return None
        return crop, (lo, hi), False

    def published(self, crop: Box) -> None:
        self.published_crop, self.unpublished = crop, None


def _same(a: Box, b: Box) -> bool:
    return bool(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]))


@numba.njit(cache=True, parallel=True)
def _z_first(layer):
    """layer (nx, ny, nz) as (nz, nx, ny) z-slices, one x slab (in cache) at a time: numpy's
    moveaxis copy of a floor's states took 0.15 s, striding across the whole grid."""
    nx, ny, nz = layer.shape
    out = np.empty((nz, nx, ny), layer.dtype)
    for i in numba.prange(nx):
        for k in range(nz):
            for j in range(ny):
                out[k, i, j] = layer[i, j, k]
    return out


@numba.njit(cache=True, parallel=True)
def _z_first_mm(distance_m):
    """distance_m (nx, ny, nz) float32 as (nz, nx, ny) uint16 millimetres, rounded as np.round
    does, in one pass (round, cast and transpose took three passes and half a second a floor)."""
    nx, ny, nz = distance_m.shape
    out = np.empty((nz, nx, ny), np.uint16)
    thousand = np.float32(1000.0)
    for i in numba.prange(nx):
        for k in range(nz):
            for j in range(ny):
                out[k, i, j] = np.uint16(np.round(distance_m[i, j, k] * thousand))
    return out
