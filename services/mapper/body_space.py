"""The robot's own body volume is free space (docs/architecture.md "Mapping"), as Nav2 clears the robot's
footprint from its costmap and nvblox clears the robot's radius around its pose: a camera never
sees the space it stands in, and with unknown space treated as occupied the robot would otherwise
start every plan inside an obstacle.

At each pose the cells within `radius_m` of the body centre, as the planner measures clearance
(the centre: the camera pose moved by the body-from-camera offset), are marked free, and so is
the capsule swept since the previous pose (the pose trail) when the step between them is short
enough to have been travelled; a longer jump (a relocalisation, a new recording, the simulator
moving between stations) clears only the sphere at the new pose. This assumes the robot did
occupy those poses: the body volume held no obstacle then. A surface that depth shows inside the
volume still wins (the planning grid marks a cell occupied from the TSDF over any free evidence).
"""

import logging
from dataclasses import dataclass

import numpy as np

from liftnav.robot_description import RobotDescription

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BodyParams:
    radius_m: float = RobotDescription().body_clearing_radius_m  # the robot description's; 0: no clearing
    centre_in_camera_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # body centre, camera frame (OpenCV axes)
    max_trail_step_m: float = 0.5  # a longer step between two poses is a jump, not travel

    def __post_init__(self) -> None:
        if self.radius_m < 0 or self.max_trail_step_m < 0:
            raise ValueError(f"the body radius and trail step must not be negative: {self}")


def body_centre_world_m(world_from_camera: np.ndarray, params: BodyParams) -> np.ndarray:
    """(3,) the body centre in the world frame for a camera pose (4x4)."""
    return world_from_camera[:3, :3] @ np.asarray(params.centre_in_camera_m, float) + world_from_camera[:3, 3]


def capsule_cells(
    a_world_m: np.ndarray,
    b_world_m: np.ndarray,
    radius_m: float,
    *,
    origin_m: np.ndarray,
    shape: tuple[int, int, int],
    cell_size_m: float,
) -> np.ndarray:
    """(N, 3) int cells of the grid whose centres lie within radius_m plus half a cell diagonal of
    the segment a-b (a sphere when a == b), clipped to the grid. The planner treats an obstacle
    cell as solid to its corners (a cell's distance less its half diagonal): clearing only the
    cells inside radius_m left the body's centre ~0.11 m of clearance from a 0.15 m body, and a
    robot on its own trail only narrow, diagonal ways out; with the half diagonal the planner sees
    the whole radius at every pose."""
    reach_m = radius_m + cell_size_m * np.sqrt(3) / 2
    lo = np.floor((np.minimum(a_world_m, b_world_m) - reach_m - origin_m) / cell_size_m).astype(int)
    hi = np.floor((np.maximum(a_world_m, b_world_m) + reach_m - origin_m) / cell_size_m).astype(int) + 1
    lo, hi = np.maximum(lo, 0), np.minimum(hi, shape)
    if np.any(hi <= lo):
        return np.zeros((0, 3), np.int64)
    cells = np.stack(np.meshgrid(*(np.arange(a, b) for a, b in zip(lo, hi)), indexing="ij"), -1).reshape(-1, 3)
    centres = origin_m + (cells + 0.5) * cell_size_m
    direction = b_world_m - a_world_m
    length2 = float(direction @ direction)
    t = np.zeros(len(cells)) if length2 < 1e-12 else np.clip((centres - a_world_m) @ direction / length2, 0.0, 1.0)
    distance = np.linalg.norm(centres - (a_world_m + t[:, None] * direction), axis=1)
    return cells[distance <= reach_m]


class BodyTrail:
    """Turns successive camera poses into the cells the body swept."""

    def __init__(self, params: BodyParams) -> None:
        self.params = params
        self.last_centre_world_m: np.ndarray | None = None
        self.jumps = 0  # steps longer than max_trail_step_m (only the new pose's sphere was cleared)

    def swept_cells(
        self, world_from_camera: np.ndarray, *, origin_m: np.ndarray, shape: tuple[int, int, int], cell_size_m: float
    ) -> np.ndarray:
        """(N, 3) cells swept since the previous pose; none when the clearing is off."""
        centre = body_centre_world_m(np.asarray(world_from_camera, float), self.params)
        previous, self.last_centre_world_m = self.last_centre_world_m, centre
        if self.params.radius_m <= 0:
            return np.zeros((0, 3), np.int64)
        step_m = 0.0 if previous is None else float(np.linalg.norm(centre - previous))
        if step_m > self.params.max_trail_step_m:
            self.jumps += 1
            log.info(
                "the body moved %.2f m between two poses (more than %.2f m): its volume is cleared at the new "
                "pose only, not along the way",
                step_m,
                self.params.max_trail_step_m,
            )
        if previous is None or step_m > self.params.max_trail_step_m:
            previous = centre
        return capsule_cells(
            previous, centre, self.params.radius_m, origin_m=origin_m, shape=shape, cell_size_m=cell_size_m
        )
