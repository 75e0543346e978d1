"""The frames a map can be fused again from when the robot's poses are corrected (issue 35): a
bounded store of keyframes, each with the depth the mapper fused (people's pixels out) and its
colour, compressed, at the pose it was fused at.

- **Which frames.** A frame is kept when the camera has moved `min_step_m` or turned
  `min_turn_deg` since the last one kept (a robot at rest adds nothing).
- **Bounded.** At `max_keyframes` the older half is thinned (every other one dropped), so the
  store spans the whole run at a lower density rather than forgetting its start.
- **Corrections** (liftnav.PoseCorrections) revise keyframe poses: a keyframe named by frame id
  (or, without one, by its stamp) takes its corrected pose, the others move by the rule of
  liftnav/pose_corrections.py.
"""

from dataclasses import dataclass, replace

import cv2
import numpy as np

from liftnav.messages import PoseCorrection
from liftnav.pose_corrections import CorrectionDeltas
from liftnav.stamps import nearest_stamp


@dataclass(frozen=True)
class KeyframeParams:
    max_keyframes: int = 600
    min_step_m: float = 0.15
    min_turn_deg: float = 15.0
    stamp_tolerance_ns: int = 1_000_000  # a correction without a frame id names the keyframe this near its stamp


@dataclass(frozen=True)
class Keyframe:
    frame_id: int
    stamp_ns: int
    world_from_camera: np.ndarray  # (4, 4)
    camera_matrix: np.ndarray  # (3, 3)
    depth_png: bytes  # uint16, as fused (people's pixels 0)
    depth_scale_per_m: float
    color_jpeg: bytes | None  # RGB order once decoded

    def depth(self) -> np.ndarray:
        return cv2.imdecode(np.frombuffer(self.depth_png, np.uint8), cv2.IMREAD_UNCHANGED)

    def color(self) -> np.ndarray | None:
        if self.color_jpeg is None:
            return None
        return cv2.cvtColor(cv2.imdecode(np.frombuffer(self.color_jpeg, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)

    @property
    def nbytes(self) -> int:
        return len(self.depth_png) + len(self.color_jpeg or b"")


@dataclass(frozen=True)
class Applied:
    """What a correction did to the store."""

    named: int  # keyframes the correction named
    moved: int  # keyframes whose pose changed (named, and those between that moved with them)
    max_shift_m: float  # the largest change of a keyframe's position


class KeyframeStore:
    def __init__(self, params: KeyframeParams | None = None) -> None:
        self.params = params or KeyframeParams()
        self.keyframes: list[Keyframe] = []  # by frame order (stamps increase)
        self.thinned = 0  # keyframes dropped to stay within max_keyframes

    def __len__(self) -> int:
        return len(self.keyframes)

    @property
    def nbytes(self) -> int:
        return sum(k.nbytes for k in self.keyframes)

    def wants(self, world_from_camera: np.ndarray) -> bool:
        """Whether a frame at this pose is a new keyframe: the camera moved or turned enough."""
        if not self.keyframes:
            return True
        last = self.keyframes[-1].world_from_camera
        step_m = float(np.linalg.norm(world_from_camera[:3, 3] - last[:3, 3]))
        cos_turn = np.clip((np.trace(last[:3, :3].T @ world_from_camera[:3, :3]) - 1) / 2, -1.0, 1.0)
        return step_m >= self.params.min_step_m or np.degrees(np.arccos(cos_turn)) >= self.params.min_turn_deg

    def add(self, frame_id: int, stamp_ns: int, world_from_camera, camera_matrix, depth: np.ndarray,
            depth_scale_per_m: float, color_rgb: np.ndarray | None) -> bool:  # fmt: skip
        """Keeps the frame when it is a new keyframe (wants); True when it was kept."""
        pose = np.asarray(world_from_camera, float)
        if not self.wants(pose):
            return False
        _, depth_png = cv2.imencode(".png", np.ascontiguousarray(depth, np.uint16))
        color_jpeg = None
        if color_rgb is not None:
            bgr = cv2.cvtColor(color_rgb, cv2.COLOR_RGB2BGR)
            color_jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()
        keyframe = Keyframe(frame_id, stamp_ns, pose, np.asarray(camera_matrix, float), depth_png.tobytes(),
                            float(depth_scale_per_m), color_jpeg)  # fmt: skip
        self.keyframes.append(keyframe)
        if len(self.keyframes) > self.params.max_keyframes:
            half = len(self.keyframes) // 2
            older = self.keyframes[:half]
            self.keyframes = older[::2] + self.keyframes[half:]
            self.thinned += len(older) - len(older[::2])
        return True

    def _index_of(self, correction: PoseCorrection) -> int | None:
        if correction.frame_id is not None:
            for i in range(len(self.keyframes) - 1, -1, -1):
                if self.keyframes[i].frame_id == correction.frame_id:
                    return i
            return None
        stamps = [k.stamp_ns for k in self.keyframes]
        return nearest_stamp(stamps, correction.stamp_ns, self.params.stamp_tolerance_ns)

    def correct(self, corrections: list[PoseCorrection]) -> Applied:
        """Revises the poses (module docstring, liftnav.pose_corrections); what it did."""
        named = {}
        for correction in corrections:
            index = self._index_of(correction)
            if index is not None:
                named[index] = np.asarray(correction.world_from_camera, float)
        if not named:
            return Applied(0, 0, 0.0)
        indices = sorted(named)
        deltas = CorrectionDeltas([self.keyframes[i].stamp_ns for i in indices],
                                  [self.keyframes[i].world_from_camera for i in indices],
                                  [named[i] for i in indices])  # fmt: skip
        moved, max_shift_m = 0, 0.0
        for i in range(indices[0], indices[-1] + 1):
            old = self.keyframes[i].world_from_camera
            new = named[i] if i in named else deltas.at(self.keyframes[i].stamp_ns) @ old
            shift_m = float(np.linalg.norm(new[:3, 3] - old[:3, 3]))
            if shift_m > 1e-9 or not np.allclose(new[:3, :3], old[:3, :3], atol=1e-9):
                moved += 1
                max_shift_m = max(max_shift_m, shift_m)
                self.keyframes[i] = replace(self.keyframes[i], world_from_camera=new)
        return Applied(len(named), moved, max_shift_m)
