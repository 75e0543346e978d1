"""A planning grid assembled from MapSlices messages (the planner keeps one per robot; the demo
and the gateway draw them)."""

from dataclasses import dataclass

import numpy as np

from liftnav.messages import MapSlices


@dataclass
class RobotMap:
    version: int
    origin_world_m: np.ndarray  # (3,) corner of cell (0, 0, 0)
    cell_size_m: float
    states: np.ndarray  # (nx, ny, nz) uint8 MapSlices.UNKNOWN / FREE / OCCUPIED
    distance_m: np.ndarray  # (nx, ny, nz) float32 to the nearest obstacle cell centre, clamped
    max_distance_m: float
    unknown_is_occupied: bool

    def extent_world_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(lowest, highest) corner of the grid, world frame, metres."""
        return self.origin_world_m, self.origin_world_m + np.asarray(self.states.shape) * self.cell_size_m


def apply_slices(current: RobotMap | None, message: MapSlices) -> RobotMap | None:
    """The map after a MapSlices message; None when it cannot be applied (an update for a grid of
    another geometry that this one cannot grow into: ask the mapper's queryable for the full map).

    A grid that grew (the same lattice, containing the old one) keeps its cells; the new ones are
    UNKNOWN at distance 0, which is what they are when unknown space is an obstacle (the mapper
    sends a full map otherwise, services/mapper/slices.py)."""
    slices, distance_mm = message.slices.to_array(), message.distance_mm.to_array()
    nx, ny, nz = message.shape_xyz
    x0, y0 = message.patch_xy_lo_cells
    if (
        slices.ndim != 3
        or slices.shape[0] != len(message.z_indices)
        or x0 + slices.shape[1] > nx
        or y0 + slices.shape[2] > ny
        or any(z >= nz for z in message.z_indices)
    ):
        raise ValueError(
            f"slices {slices.shape} at x, y {x0}, {y0} for z {message.z_indices[:3]}... do not fit a grid of shape "
            f"{message.shape_xyz}"
        )
    if distance_mm.shape != slices.shape:
        raise ValueError(f"distance slices {distance_mm.shape} do not match the state slices {slices.shape}")
    if message.full and (slices.shape[1:] != (nx, ny) or sorted(message.z_indices) != list(range(nz))):
        raise ValueError(f"a full map of shape {message.shape_xyz} came with slices {slices.shape} only")
    origin = np.asarray(message.origin_world_m)
    if message.full:
        states = np.zeros(message.shape_xyz, np.uint8)
        distance_m = np.zeros(message.shape_xyz, np.float32)
    elif current is None:
        return None
    else:
        grown = _grown(current, origin, message)
        if grown is None:
            return None
        states, distance_m = grown
    patch = (slice(x0, x0 + slices.shape[1]), slice(y0, y0 + slices.shape[2]), message.z_indices)
    states[patch] = np.moveaxis(slices, 0, 2)
    distance_m[patch] = np.moveaxis(distance_mm, 0, 2).astype(np.float32) / 1000.0
    return RobotMap(
        message.map_version,
        origin,
        message.cell_size_m,
        states,
        distance_m,
        message.max_distance_m,
        message.unknown_is_occupied,
    )


def _grown(current: RobotMap, origin: np.ndarray, message: MapSlices) -> tuple[np.ndarray, np.ndarray] | None:
    """Copies of the current map's layers in the message's geometry, or None when that is not the
    current grid or one grown from it on the same lattice."""
    if current.cell_size_m != message.cell_size_m or current.unknown_is_occupied != message.unknown_is_occupied:
        return None
    offset_cells = (current.origin_world_m - origin) / message.cell_size_m
    offset = np.round(offset_cells).astype(int)
    end = offset + np.asarray(current.states.shape)
    if not np.allclose(offset_cells, offset, atol=1e-3) or np.any(offset < 0) or np.any(end > message.shape_xyz):
        return None
    if tuple(message.shape_xyz) == current.states.shape:
        return current.states.copy(), current.distance_m.copy()
    if not message.unknown_is_occupied:
        return None  # the cells gained are unknown, but their distances are not 0: a full map is needed
    states = np.full(message.shape_xyz, MapSlices.UNKNOWN, np.uint8)
    distance_m = np.zeros(message.shape_xyz, np.float32)
    inside = tuple(slice(int(a), int(b)) for a, b in zip(offset, end))
    states[inside], distance_m[inside] = current.states, current.distance_m
    return states, distance_m
