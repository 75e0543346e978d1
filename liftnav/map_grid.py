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


def apply_slices(current: RobotMap | None, message: MapSlices) -> RobotMap | None:
    """The map after a MapSlices message; None when it cannot be applied (a partial update
    for a grid of another geometry: ask the mapper's queryable for the full map)."""
    slices = message.slices.to_array()
    nx, ny, nz = message.shape_xyz
    if slices.shape != (len(message.z_indices), nx, ny) or any(z >= nz for z in message.z_indices):
        raise ValueError(f"slices {slices.shape} do not fit a grid of shape {message.shape_xyz}")
    origin = np.asarray(message.origin_world_m)
    same_geometry = (
        current is not None
        and current.states.shape == tuple(message.shape_xyz)
        and np.allclose(current.origin_world_m, origin)
        and current.cell_size_m == message.voxel_size_m
    )
    if message.full:
        states = np.zeros(message.shape_xyz, np.uint8)
    elif same_geometry:
        states = current.states.copy()
    else:
        return None
    states[:, :, message.z_indices] = np.moveaxis(slices, 0, 2)
    return RobotMap(message.map_version, origin, message.voxel_size_m, states)
