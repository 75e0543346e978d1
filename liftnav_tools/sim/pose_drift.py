"""Poses as a real robot reports them: odometry that drifts, and the loop closures of a SLAM
system that corrects it (issue 35). `liftnav play --drift-percent P` and the simulated robot
stream true frames with the drifted poses, and publish the corrections on
`<robot>/pose/corrections` as a SLAM system would.

- **Drift** is a world-frame error E that the robot's pose carries (reported = E @ true). Each
  step adds `percent` % of the distance travelled to its position error, in a direction that
  wanders over `wander_m` of path (so the error grows with the distance, as odometry's does, not
  with its square root), and `yaw_deg_per_m` of heading error about the robot's reported
  position, so that what it flies next drifts sideways too.
- **Loop closures.** Keyframes are laid down every `keyframe_spacing_m` of true path. When the
  camera comes back within `loop_radius_m` of a keyframe laid down at least `loop_min_path_m` of
  path before, facing within `loop_max_angle_deg` of it, the loop closes: the corrections are the
  true poses of the keyframes since the last closure, and of the frame now; the error is gone
  from then on (the SLAM system's estimate is right again), and drift starts anew. With no
  drift (0 %) there is nothing to correct, and no closure is made.

Seeded (`seed`): the same true stream gives the same drift and the same closures.
"""

from dataclasses import dataclass

import numpy as np

from liftnav.messages import PoseCorrection

YAW_DEG_PER_M_PER_PERCENT = 0.05  # heading drift with the position's: 0.1 deg/m at 2 %


@dataclass(frozen=True)
class DriftParams:
    percent: float = 0.0  # position error per distance travelled
    seed: int = 0
    yaw_deg_per_m: float | None = None  # None: percent x YAW_DEG_PER_M_PER_PERCENT
    wander_m: float = 2.0  # the error's direction turns over about this much path
    keyframe_spacing_m: float = 0.25
    loop_radius_m: float = 0.4
    loop_min_path_m: float = 3.0
    loop_max_angle_deg: float = 45.0

    def __post_init__(self) -> None:
        if not 0 <= self.percent <= 50:
            raise ValueError(f"percent: the drift must be 0 to 50 % of the distance travelled, not {self.percent}")
        for name in ("wander_m", "keyframe_spacing_m", "loop_radius_m", "loop_min_path_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, not {getattr(self, name)}")


@dataclass(frozen=True)
class Keyframe:
    frame_id: int
    stamp_ns: int
    world_from_camera: np.ndarray  # (4, 4), true
    path_m: float  # true path length when it was laid down


@dataclass(frozen=True)
class LoopClosure:
    frame_id: int
    corrections: list[PoseCorrection]
    drift_m: float  # how far the reported pose was from the true one when the loop closed
    with_frame_id: int  # the keyframe the camera came back to
    error: np.ndarray  # (4, 4) the drift then: reported = error @ true (a SLAM's map -> odom takes it back)


def _about_z(yaw_rad: float, centre_m: np.ndarray) -> np.ndarray:
    """The world-frame rotation by yaw about the vertical axis through centre_m."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    turn = np.eye(4)
    turn[:2, :2] = [[c, -s], [s, c]]
    turn[:3, 3] = centre_m - turn[:3, :3] @ centre_m
    return turn


class DriftingPoses:
    """Feed true camera poses in order (step); each gives the pose the robot reports and, when a
    loop closes there, the LoopClosure."""

    def __init__(self, params: DriftParams) -> None:
        self.params = params
        self._rng = np.random.default_rng(params.seed)
        self._yaw_rad_per_m = np.radians(
            params.percent * YAW_DEG_PER_M_PER_PERCENT if params.yaw_deg_per_m is None else params.yaw_deg_per_m
        )
        self.error = np.eye(4)  # reported = error @ true
        self._direction = self._unit(self._rng.normal(size=3) * [1.0, 1.0, 0.3])
        self._turn_sign = float(self._rng.choice([-1.0, 1.0]))
        self._last_true: np.ndarray | None = None
        self.path_m = 0.0
        self._keyframes: list[Keyframe] = []  # since the last closure
        self._older: list[Keyframe] = []  # corrected already: places a loop can close at
        self._last_closure_path_m = 0.0
        self.closures: list[LoopClosure] = []

    @staticmethod
    def _unit(v: np.ndarray) -> np.ndarray:
        return v / max(float(np.linalg.norm(v)), 1e-12)

    def step(self, frame_id: int, stamp_ns: int, true_world_from_camera) -> tuple[np.ndarray, LoopClosure | None]:
        """(the reported world_from_camera (4, 4), the loop closure this frame made or None)."""
        true = np.asarray(true_world_from_camera, float)
        step_m = 0.0 if self._last_true is None else float(np.linalg.norm(true[:3, 3] - self._last_true[:3, 3]))
        self._last_true = true
        self.path_m += step_m
        if step_m > 0 and self.params.percent > 0:
            p = self.params
            wander = np.sqrt(step_m / p.wander_m)
            self._direction = self._unit(self._direction + wander * self._rng.normal(size=3) * [1.0, 1.0, 0.3])
            if self._rng.random() < step_m / (4 * p.wander_m):
                self._turn_sign = -self._turn_sign
            reported_m = (self.error @ true)[:3, 3]
            shift = np.eye(4)
            shift[:3, 3] = p.percent / 100 * step_m * self._direction
            self.error = shift @ _about_z(self._turn_sign * self._yaw_rad_per_m * step_m, reported_m) @ self.error
        closure = self._close_loop(frame_id, stamp_ns, true) if self.params.percent > 0 else None
        return self.error @ true, closure

    def _close_loop(self, frame_id: int, stamp_ns: int, true: np.ndarray) -> LoopClosure | None:
        p = self.params
        if not self._keyframes or self.path_m - self._keyframes[-1].path_m >= p.keyframe_spacing_m:
            self._keyframes.append(Keyframe(frame_id, stamp_ns, true, self.path_m))
        if self.path_m - self._last_closure_path_m < p.loop_min_path_m:
            return None
        cos_max = np.cos(np.radians(p.loop_max_angle_deg))
        for keyframe in self._older + self._keyframes:
            if self.path_m - keyframe.path_m < p.loop_min_path_m:
                break  # laid down in order: the rest are nearer along the path
            near = np.linalg.norm(keyframe.world_from_camera[:3, 3] - true[:3, 3]) <= p.loop_radius_m
            facing = float(keyframe.world_from_camera[:3, 2] @ true[:3, 2]) >= cos_max
            if near and facing:
                return self._closed(frame_id, stamp_ns, true, keyframe)
        return None

    def _closed(self, frame_id: int, stamp_ns: int, true: np.ndarray, at: Keyframe) -> LoopClosure:
        error = self.error
        drift_m = float(np.linalg.norm((error @ true)[:3, 3] - true[:3, 3]))
        revised = [k for k in self._keyframes if k.frame_id != frame_id] + [Keyframe(frame_id, stamp_ns, true, 0.0)]
        corrections = [PoseCorrection(frame_id=k.frame_id, stamp_ns=k.stamp_ns,
                                      world_from_camera=k.world_from_camera.tolist()) for k in revised]  # fmt: skip
        self._older += self._keyframes
        self._keyframes = []
        self.error = np.eye(4)
        self._last_closure_path_m = self.path_m
        closure = LoopClosure(frame_id, corrections, drift_m, at.frame_id, error)
        self.closures.append(closure)
        return closure
