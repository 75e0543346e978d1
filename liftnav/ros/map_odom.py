"""A SLAM system's `map -> odom` transform as pose corrections (issue 35). slam_toolbox, AMCL
and Cartographer keep odometry's frame in place by publishing map -> odom: it creeps while they
track and jumps when a loop closes. A jump (more than `jump_m` or `jump_deg` between two samples)
says that the robot's map-frame poses since the last one were off: by nothing just after it and
by the whole jump (delta = new @ old^-1) just before this one, the drift having grown between.
Each frame forwarded since moves by the delta scaled to its time between the two (translation
linearly, rotation along its axis); the frames after come with the new transform already."""

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from liftnav.messages import PoseCorrection


@dataclass(frozen=True)
class JumpParams:
    jump_m: float = 0.02
    jump_deg: float = 0.5


@dataclass(frozen=True)
class Jump:
    stamp_ns: int
    delta: np.ndarray  # (4, 4) world-frame: new map_from_odom @ old^-1
    since_ns: int | None  # the jump before (None: the frames from the first on)

    @property
    def shift_m(self) -> float:
        return float(np.linalg.norm(self.delta[:3, 3]))


class MapOdomJumps:
    """Feed map -> odom samples in stamp order (add); each jump is returned once."""

    def __init__(self, params: JumpParams | None = None) -> None:
        self.params = params or JumpParams()
        self._last: tuple[int, np.ndarray] | None = None
        self._last_jump_ns: int | None = None
        self.jumps = 0

    def add(self, stamp_ns: int, map_from_odom: np.ndarray) -> Jump | None:
        matrix = np.asarray(map_from_odom, float)
        last, self._last = self._last, (stamp_ns, matrix)
        if last is None or stamp_ns <= last[0]:
            return None
        delta = matrix @ np.linalg.inv(last[1])
        turn_deg = np.degrees(np.linalg.norm(Rotation.from_matrix(delta[:3, :3]).as_rotvec()))
        if np.linalg.norm(delta[:3, 3]) <= self.params.jump_m and turn_deg <= self.params.jump_deg:
            return None
        jump = Jump(stamp_ns, delta, self._last_jump_ns)
        self._last_jump_ns = stamp_ns
        self.jumps += 1
        return jump


def scaled(delta: np.ndarray, fraction: float) -> np.ndarray:
    """The rigid motion `fraction` of the way from identity to delta."""
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(fraction * Rotation.from_matrix(delta[:3, :3]).as_rotvec()).as_matrix()
    out[:3, 3] = fraction * delta[:3, 3]
    return out


def corrections_for(jump: Jump, frames: list[tuple[int, int, np.ndarray]]) -> list[PoseCorrection]:
    """The corrected poses of the frames (frame_id, stamp_ns, world_from_camera as forwarded)
    stamped since the jump before, up to this one."""
    chosen = [f for f in frames if f[1] < jump.stamp_ns and (jump.since_ns is None or f[1] > jump.since_ns)]
    if not chosen:
        return []
    start_ns = jump.since_ns if jump.since_ns is not None else chosen[0][1]
    span_ns = max(jump.stamp_ns - start_ns, 1)
    return [PoseCorrection(frame_id=frame_id, stamp_ns=stamp_ns,
                           world_from_camera=(scaled(jump.delta, (stamp_ns - start_ns) / span_ns) @ pose).tolist())
            for frame_id, stamp_ns, pose in chosen]  # fmt: skip
