"""People as obstacles while they are seen: the mapper keeps them out of its map and says where
they stand (PeopleSeen, keys.people); the planner plans and checks on its map with each person
seen within SEEN_FOR_S burned in as an occupied upright cylinder, widened by MARGIN_M and by how
far a person walks (WALK_M_S) since they were seen, the distance field recomputed around them.
A person not seen again for SEEN_FOR_S is gone from the grid."""

import dataclasses
import threading
import time

import numpy as np

from liftnav.distance_field import update_distance_field
from liftnav.map_grid import RobotMap
from liftnav.messages import MapSlices, PeopleSeen

SEEN_FOR_S = 1.0
MARGIN_M = 0.1
WALK_M_S = 1.5


class PeopleAround:
    """The newest PeopleSeen of each robot, as it arrived (a bus callback's)."""

    def __init__(self, clock=time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._newest: dict[str, tuple[float, PeopleSeen]] = {}

    def on_people(self, _key: str, message: PeopleSeen) -> None:
        with self._lock:
            self._newest[message.robot_id] = (self._clock(), message)

    def seen(self, robot_id: str) -> PeopleSeen | None:
        """The robot's people seen within SEEN_FOR_S, or None when there are none."""
        with self._lock:
            arrived = self._newest.get(robot_id)
        if arrived is None or not arrived[1].people or self._clock() - arrived[0] > SEEN_FOR_S:
            return None
        return arrived[1]


def reach_m(person, seen: PeopleSeen) -> float:
    """How far from a person's axis they are an obstacle: their radius, MARGIN_M, and a walk since."""
    return person.radius_m + MARGIN_M + WALK_M_S * max(0, seen.stamp_ns - person.stamp_ns) / 1e9


def covering(seen: PeopleSeen, start_world_m, robot_radius_m: float) -> bool:
    """Whether a person's reach comes within robot_radius_m of the start (across the floor)."""
    start = np.asarray(start_world_m, float)[:2]
    return any(np.hypot(*(np.asarray(p.centre_world_m[:2]) - start)) < reach_m(p, seen) + robot_radius_m
               for p in seen.people)  # fmt: skip


def with_people(robot_map: RobotMap, seen: PeopleSeen, *, robot_at=None) -> RobotMap:
    """A copy of the map with the people burned in as occupied cells, distances updated. With
    robot_at = (start_world_m, robot_radius_m), a person's reach stops a cell short of the robot's
    body there: the robot is where it is, no person stands in it (a reach widened by a walk, or a
    person who came up beside it, would block its start and every plan from it)."""
    states, distance_m = robot_map.states.copy(), robot_map.distance_m.copy()
    cell, origin = robot_map.cell_size_m, robot_map.origin_world_m
    lo_all, hi_all = None, None
    for person in seen.people:
        reach = reach_m(person, seen)
        centre = np.asarray(person.centre_world_m)
        if robot_at is not None:
            away_m = float(np.hypot(*(centre[:2] - np.asarray(robot_at[0], float)[:2])))
            reach = min(reach, away_m - robot_at[1] - cell)
            if reach <= 0:
                continue
        low = np.array([*(centre[:2] - reach), person.z_range_m[0] - MARGIN_M])
        high = np.array([*(centre[:2] + reach), person.z_range_m[1] + MARGIN_M])
        lo = np.clip(np.floor((low - origin) / cell).astype(int), 0, states.shape)
        hi = np.clip(np.ceil((high - origin) / cell).astype(int), 0, states.shape)
        if np.any(hi <= lo):
            continue  # outside the map
        box = tuple(slice(a, b) for a, b in zip(lo, hi))
        ix, iy = (origin[k] + (np.arange(lo[k], hi[k]) + 0.5) * cell for k in range(2))
        inside = np.hypot(ix[:, None] - centre[0], iy[None, :] - centre[1]) <= reach
        states[box][inside] = MapSlices.OCCUPIED
        lo_all = lo if lo_all is None else np.minimum(lo_all, lo)
        hi_all = hi if hi_all is None else np.maximum(hi_all, hi)
    if lo_all is None:
        return robot_map

    def obstacle_in(box):
        unknown = robot_map.unknown_is_occupied & (states[box] == MapSlices.UNKNOWN)
        return (states[box] == MapSlices.OCCUPIED) | unknown

    update_distance_field(distance_m, obstacle_in, lo_all, hi_all, cell_size_m=cell,
                          max_distance_m=robot_map.max_distance_m)  # fmt: skip
    return dataclasses.replace(robot_map, states=states, distance_m=distance_m)
