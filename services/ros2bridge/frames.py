"""A ROS robot's camera streams as LiftNav frames: colour and depth paired by stamp (nearest
within a tolerance), the pose looked up in the tf tree at the colour stamp (a frame waits up to
pose_wait for its tf), the simulator's instance image attached when one is streamed."""

import threading
from collections import deque
from dataclasses import dataclass

import numpy as np

from liftnav.images import encode_png
from liftnav.messages import CameraIntrinsics
from liftnav.ros.images import colour_bytes, depth_m, depth_png, intrinsics_of, mono16
from liftnav.ros.messages import matrix_of, stamp_ns
from liftnav.ros.tf_tree import TfTree

KEPT = 30  # recent images of each stream kept for pairing
TF_KEPT_NS = 10_000_000_000  # moving tf edges keep this much history


@dataclass
class PairedFrame:
    stamp_ns: int
    world_from_camera: np.ndarray
    intrinsics: CameraIntrinsics
    color_encoding: str
    color: bytes
    depth_png: bytes
    instance_png: bytes | None


class FramePairing:
    """Thread-safe: the bus callbacks add, `ready()` hands out the frames that are complete."""

    def __init__(self, *, world_frame: str, camera_frame: str, tolerance_ns: int, pose_wait_ns: int) -> None:
        self.world_frame, self.camera_frame = world_frame, camera_frame
        self.tolerance_ns, self.pose_wait_ns = tolerance_ns, pose_wait_ns
        self.tf = TfTree()
        self.intrinsics: CameraIntrinsics | None = None
        self._colour: deque = deque(maxlen=KEPT)  # (stamp, encoding, bytes, frame_id)
        self._depth: deque = deque(maxlen=KEPT)  # (stamp, png)
        self._instance: deque = deque(maxlen=KEPT)  # (stamp, png)
        self._lock = threading.Lock()
        self.dropped = {"no_depth": 0, "no_pose": 0, "no_camera_info": 0}
        self.last_pose_error = ""

    def add_colour(self, message) -> None:
        stamp, frame_id = stamp_ns(message.header), message.header.frame_id
        encoding, data = colour_bytes(message)
        with self._lock:
            self._colour.append((stamp, encoding, data, frame_id))

    def add_depth(self, message) -> None:
        png = depth_png(depth_m(message))
        with self._lock:
            self._depth.append((stamp_ns(message.header), png))

    def add_instance(self, message) -> None:
        png = encode_png(mono16(message))
        with self._lock:
            self._instance.append((stamp_ns(message.header), png))

    def add_camera_info(self, message) -> None:
        self.intrinsics = intrinsics_of(message)

    def add_transforms(self, message, *, static: bool) -> None:
        with self._lock:
            for t in message.transforms:
                self.tf.add(
                    t.header.frame_id, t.child_frame_id, stamp_ns(t.header), matrix_of(t.transform), static=static
                )

    def add_odometry(self, message) -> None:
        """Odometry's pose is world_from_child (its header's frame taken as the world frame)."""
        world_from_child = matrix_of(message.pose.pose)
        with self._lock:
            self.tf.add(
                self.world_frame, message.child_frame_id, stamp_ns(message.header), world_from_child, static=False
            )

    def lookup(self, target: str, source: str, stamp_ns: int) -> np.ndarray:
        """target_from_source in the tf tree at the stamp (LookupError with a sentence)."""
        with self._lock:
            return self.tf.lookup(target, source, stamp_ns, self.tolerance_ns)

    def _nearest(self, items, stamp: int):
        best = min(items, key=lambda item: abs(item[0] - stamp), default=None)
        return best if best is not None and abs(best[0] - stamp) <= self.tolerance_ns else None

    def ready(self, now_stamp_ns: int) -> list[PairedFrame]:
        """Frames whose colour has a depth and a pose; a colour that waited longer than pose_wait
        (by the newest stamp seen) without them is dropped and counted."""
        out = []
        with self._lock:
            self.tf.prune(now_stamp_ns - TF_KEPT_NS)
            waiting = deque()
            while self._colour:
                stamp, encoding, data, frame_id = self._colour.popleft()
                depth = self._nearest(self._depth, stamp)
                camera = self.camera_frame or frame_id
                pose = None
                if depth is not None:
                    try:
                        pose = self.tf.lookup(self.world_frame, camera, stamp, self.tolerance_ns)
                    except LookupError as error:
                        self.last_pose_error = str(error)
                if depth is not None and pose is not None and self.intrinsics is not None:
                    instance = self._nearest(self._instance, stamp)
                    out.append(PairedFrame(stamp, pose, self.intrinsics, encoding, data, depth[1],
                                           None if instance is None else instance[1]))  # fmt: skip
                elif now_stamp_ns - stamp > self.pose_wait_ns:
                    reason = "no_depth" if depth is None else "no_pose" if pose is None else "no_camera_info"
                    self.dropped[reason] += 1
                else:
                    waiting.append((stamp, encoding, data, frame_id))
            self._colour.extend(waiting)
        return out
