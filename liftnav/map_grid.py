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
    """The map after a MapSlices message; None when it cannot be applied (a partial update
    for a grid of another geometry: ask the mapper's queryable for the full map)."""
    slices, distance_mm = message.slices.to_array(), message.distance_mm.to_array()
    nx, ny, nz = message.shape_xyz
    if slices.shape != (len(message.z_indices), nx, ny) or any(z >= nz for z in message.z_indices):
        raise ValueError(f"slices {slices.shape} do not fit a grid of shape {message.shape_xyz}")
    if distance_mm.shape != slices.shape:
        raise ValueError(f"distance slices {distance_mm.shape} do not match the state slices {slices.shape}")
    origin = np.asarray(message.origin_world_m)
    same_geometry = (
        current is not None
        and current.states.shape == tuple(message.shape_xyz)
        and np.allclose(current.origin_world_m, origin)
        and current.cell_size_m == message.cell_size_m
    )
    if message.full:
        states = np.zeros(message.shape_xyz, np.uint8)
        distance_m = np.zeros(message.shape_xyz, np.float32)
    elif same_geometry:
        states, distance_m = current.states.copy(), current.distance_m.copy()
    else:
        return None
    states[:, :, message.z_indices] = np.moveaxis(slices, 0, 2)
    distance_m[:, :, message.z_indices] = np.moveaxis(distance_mm, 0, 2).astype(np.float32) / 1000.0
    return RobotMap(
        message.map_version,
        origin,
        message.cell_size_m,
        states,
        distance_m,
        message.max_distance_m,
        message.unknown_is_occupied,
    )
