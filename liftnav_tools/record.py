"""`liftnav record`: a robot's session from the bus, in MCAP with Foxglove's schemas (foxglove-sdk),
so it opens in Foxglove (and anything that reads MCAP); `--live PORT` serves the same channels
to Foxglove over its WebSocket protocol while recording.

/camera/image        foxglove.CompressedImage  every frame's colour, frame `camera`
/camera/calibration  foxglove.CameraCalibration
/tf                  foxglove.FrameTransform   world -> camera, each frame
/map                 foxglove.PointCloud       the centres of the planning grid's occupied cells
/objects             foxglove.SceneUpdate      a translucent box and a label per lifted object
/trajectories        foxglove.SceneUpdate      each trajectory sent to the robot, as a line strip

MCAP rather than Rerun's .rrd: foxglove-sdk is 19 MB against rerun-sdk's 558 MB, and MCAP is the
format ROS 2 itself records (rosbag2's default storage), so one file opens in Foxglove, in
`ros2 bag`-adjacent tools and in any MCAP reader.
"""

import logging
import threading

import numpy as np
import zenoh
from scipy.spatial.transform import Rotation

from liftnav import keys
from liftnav.bus import BusCounters, subscribe
from liftnav.map_grid import apply_slices
from liftnav.messages import MapSlices, ObjectList, RGBDFrame, Trajectory

log = logging.getLogger(__name__)

WORLD_FRAME, CAMERA_FRAME = "world", "camera"


def _stamp(stamp_ns: int):
    from foxglove.messages import Timestamp

    return Timestamp(sec=int(stamp_ns // 1_000_000_000), nsec=int(stamp_ns % 1_000_000_000))


def _pose(xyz, quaternion_xyzw=(0.0, 0.0, 0.0, 1.0)):
    from foxglove.messages import Pose, Quaternion, Vector3

    x, y, z, w = (float(v) for v in quaternion_xyzw)
    return Pose(
        position=Vector3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2])), orientation=Quaternion(x=x, y=y, z=z, w=w)
    )


class Recorder:
    """Subscribes to one robot's frames, map, objects and trajectories and logs them until closed."""

    def __init__(self, session: zenoh.Session, robot_id: str, out_path, *, live_port: int | None = None) -> None:
        import foxglove
        from foxglove import channels

        # The SDK's Rust side logs through Python's logging, which takes the GIL: a live client
        # connecting (its INFO and DEBUG lines, under the context's lock) while close() holds the
        # GIL and waits for that lock deadlocked a test process. Warnings and errors only.
        foxglove.set_log_level("WARNING")
        self.robot_id = robot_id
        self.context = foxglove.Context()
        self.writer = foxglove.open_mcap(str(out_path), allow_overwrite=True, context=self.context)
        self.server = foxglove.start_server(port=live_port, context=self.context) if live_port else None
        self.image = channels.CompressedImageChannel("/camera/image", context=self.context)
        self.calibration = channels.CameraCalibrationChannel("/camera/calibration", context=self.context)
        self.tf = channels.FrameTransformChannel("/tf", context=self.context)
        self.map = channels.PointCloudChannel("/map", context=self.context)
        self.objects = channels.SceneUpdateChannel("/objects", context=self.context)
        self.trajectories = channels.SceneUpdateChannel("/trajectories", context=self.context)
        self.counts = {"frames": 0, "maps": 0, "object_updates": 0, "trajectories": 0}
        self.counters = BusCounters()
        self._lock = threading.Lock()
        self._map = None
        self._subscribers = [
            subscribe(session, keys.rgbd(robot_id), RGBDFrame, self._on_frame, self.counters),
            subscribe(session, keys.map_slices(robot_id), MapSlices, self._on_map, self.counters),
            subscribe(session, keys.objects(robot_id), ObjectList, self._on_objects, self.counters),
            subscribe(session, keys.trajectory(robot_id), Trajectory, self._on_trajectory, self.counters),
        ]

    def _on_frame(self, _key: str, frame: RGBDFrame) -> None:
        from foxglove.messages import CameraCalibration, CompressedImage, FrameTransform, Quaternion, Vector3

        stamp = _stamp(frame.stamp_ns)
        pose = np.asarray(frame.world_from_camera)
        x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
        with self._lock:
            self.tf.log(FrameTransform(timestamp=stamp, parent_frame_id=WORLD_FRAME, child_frame_id=CAMERA_FRAME,
                                       translation=Vector3(x=pose[0, 3], y=pose[1, 3], z=pose[2, 3]),
                                       rotation=Quaternion(x=x, y=y, z=z, w=w)), log_time=frame.stamp_ns)  # fmt: skip
            k = frame.intrinsics.matrix()
            self.calibration.log(CameraCalibration(
                timestamp=stamp, frame_id=CAMERA_FRAME, width=frame.intrinsics.width_px,
                height=frame.intrinsics.height_px, distortion_model="plumb_bob", D=[0.0] * 5,
                K=k.reshape(-1).tolist(), R=np.eye(3).reshape(-1).tolist(),
                P=np.hstack([k, np.zeros((3, 1))]).reshape(-1).tolist()), log_time=frame.stamp_ns)  # fmt: skip
            self.image.log(CompressedImage(timestamp=stamp, frame_id=CAMERA_FRAME, data=frame.color,
                                           format=frame.color_encoding), log_time=frame.stamp_ns)  # fmt: skip
            self.counts["frames"] += 1

    def _on_map(self, _key: str, message: MapSlices) -> None:
        from foxglove.messages import PackedElementField, PackedElementFieldNumericType, PointCloud

        with self._lock:
            updated = apply_slices(self._map, message)
            if updated is None:
                return  # a partial update of a map not held yet: the next full one will do
            self._map = updated
            occupied = np.argwhere(updated.states == MapSlices.OCCUPIED)
            centres = (updated.origin_world_m + (occupied + 0.5) * updated.cell_size_m).astype(np.float32)
            fields = [PackedElementField(name=axis, offset=4 * i, type=PackedElementFieldNumericType.Float32)
                      for i, axis in enumerate("xyz")]  # fmt: skip
            cloud = PointCloud(timestamp=_stamp(message.stamp_ns), frame_id=WORLD_FRAME, pose=_pose((0, 0, 0)),
                               point_stride=12, fields=fields, data=centres.tobytes())  # fmt: skip
            self.map.log(cloud, log_time=message.stamp_ns)
            self.counts["maps"] += 1

    def _on_objects(self, _key: str, objects: ObjectList) -> None:
        from foxglove.messages import (
            Color,
            CubePrimitive,
            SceneEntity,
            SceneEntityDeletion,
            SceneEntityDeletionType,  # fmt: skip
            SceneUpdate,
            TextPrimitive,
            Vector3,
        )

        entities = []
        for obj in objects.objects:
            lo, hi = np.asarray(obj.aabb_min_world_m), np.asarray(obj.aabb_max_world_m)
            size = np.maximum(hi - lo, 0.01)
            cube = CubePrimitive(pose=_pose((lo + hi) / 2), size=Vector3(x=size[0], y=size[1], z=size[2]),
                                 color=Color(r=0.1, g=0.6, b=1.0, a=0.4))  # fmt: skip
            text = TextPrimitive(pose=_pose(((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + 0.15)), billboard=True,
                                 font_size=14.0, scale_invariant=True, color=Color(r=1, g=1, b=1, a=1),
                                 text=f"{obj.label} #{obj.id}")  # fmt: skip
            entities.append(SceneEntity(frame_id=WORLD_FRAME, id=f"object-{obj.id}", cubes=[cube], texts=[text],
                                        timestamp=_stamp(obj.last_seen_ns)))  # fmt: skip
        update = SceneUpdate(deletions=[SceneEntityDeletion(type=SceneEntityDeletionType.All)], entities=entities)
        with self._lock:
            self.objects.log(update)
            self.counts["object_updates"] += 1

    def _on_trajectory(self, _key: str, trajectory: Trajectory) -> None:
        from foxglove.messages import Color, LinePrimitive, LinePrimitiveLineType, Point3, SceneEntity, SceneUpdate

        points = [Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in trajectory.points_world_m.to_array()]
        line = LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_pose((0, 0, 0)), thickness=0.03,
                             points=points, color=Color(r=1.0, g=0.5, b=0.0, a=1.0))  # fmt: skip
        entity = SceneEntity(frame_id=WORLD_FRAME, id=f"goal-{trajectory.goal_id}", lines=[line])
        with self._lock:
            self.trajectories.log(SceneUpdate(entities=[entity]))
            self.counts["trajectories"] += 1

    def close(self) -> dict:
        """Stops recording and finishes the file; returns what was recorded."""
        for subscriber in self._subscribers:
            subscriber.undeclare()
        with self._lock:
            if self.server is not None:  # first: no client registers while the file is finished
                self.server.stop()
            self.writer.close()
        return dict(self.counts)
