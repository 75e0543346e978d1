"""The planner's answer to "does the rest of this trajectory still keep the robot radius from the
map as it is now?" (keys.plan_check): the navigator asks it on every new map version for the
trajectory the robot flies, and replans when it does not."""

import numpy as np

from liftnav.distance_field import SurfaceDistanceField, keeps_radius
from liftnav.map_grid import RobotMap
from liftnav.messages import TrajectoryCheck, TrajectoryCheckReply
from liftnav.polyline import arclength_m, resample
from services.planner.trajectory import CLEARANCE_SPACING_M


def clearance_m(robot_map: RobotMap, points_world_m: np.ndarray) -> np.ndarray:
    """(N,) the map's surface distance at the points, from the part of its field around them only."""
    cell = robot_map.cell_size_m
    cells = np.floor((points_world_m - robot_map.origin_world_m) / cell).astype(int)
    lo = np.clip(cells.min(axis=0) - 2, 0, np.array(robot_map.distance_m.shape) - 1)
    hi = np.clip(cells.max(axis=0) + 3, 1, robot_map.distance_m.shape)
    window = robot_map.distance_m[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    return SurfaceDistanceField(window, robot_map.origin_world_m + lo * cell, cell).sample(points_world_m)[0]


def check_trajectory(
    request: TrajectoryCheck, robot_map: RobotMap | None, robot_radius_m: float
) -> TrajectoryCheckReply:
    """The clearance of the trajectory's rest, sampled every CLEARANCE_SPACING_M or closer."""
    common = dict(request_id=request.request_id, robot_radius_m=robot_radius_m)
    if robot_map is None:
        return TrajectoryCheckReply(map_version=-1, keeps_radius=None, **common)
    points = request.points_world_m.to_array().reshape(-1, 3)
    if len(points) < 2 or arclength_m(points)[-1] < CLEARANCE_SPACING_M:
        samples = points[:1] if len(points) else np.zeros((0, 3))
    else:
        samples = resample(points, CLEARANCE_SPACING_M)
    if len(samples) == 0:
        return TrajectoryCheckReply(map_version=robot_map.version, keeps_radius=True, **common)
    clearance = clearance_m(robot_map, samples)
    closest = int(np.argmin(clearance))
    return TrajectoryCheckReply(
        map_version=robot_map.version,
        min_clearance_m=float(clearance[closest]),
        closest_world_m=tuple(float(v) for v in samples[closest]),
        keeps_radius=keeps_radius(float(clearance[closest]), robot_radius_m),
        **common,
    )
