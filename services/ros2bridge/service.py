"""The ROS 2 bridge's run loop (settings.py; the wire format in wire.py).

In: the robot's colour, depth and camera info, /tf and /tf_static (or Odometry), and the
simulator's instance image when there is one, paired into LiftNav `rgbd` and `pose`.
Out: each trajectory for the robot as nav_msgs/Path, its lifted objects as
visualization_msgs/MarkerArray and (latched) vision_msgs/Detection3DArray, its map's slice at
camera height as nav_msgs/OccupancyGrid, with rmw_zenoh's attachment and graph tokens (none in
ros2dds mode). Goals: the NavigateToObject action (action_server.py). A sample that does not
decode is logged, counted and dropped.
"""

import json
import logging
import threading
import time
from collections import Counter, deque

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import (
    DELIVER,
    BusCounters,
    declare_presence,
    declare_publisher,
    declare_status,
    open_session,
    subscribe,
)
from liftnav.map_grid import apply_slices
from liftnav.messages import (
    MapSlices,
    ObjectList,
    PoseCorrection,
    PoseCorrections,
    RGBDFrame,
    RobotPose,
    Trajectory,
)
from liftnav.ros.images import DEPTH_PNG_UNITS_PER_M
from liftnav.ros.map_odom import JumpParams, MapOdomJumps, corrections_for
from liftnav.ros.messages import ROS2, matrix_of, stamp_ns
from services.ros2bridge import to_ros, wire
from services.ros2bridge.action_server import NavigateToObjectServer
from services.ros2bridge.frames import FramePairing
from services.ros2bridge.settings import Ros2BridgeSettings

log = logging.getLogger(__name__)

IMAGE, COMPRESSED = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"
MAP_QUERY_TIMEOUT_S = 2.0
FORWARDED_KEPT = 100_000  # frames forwarded since the last map -> odom jump, for its corrections
ROBOT_RETRY_S = 2.0  # a robot's router not reachable yet (the robot is off, or still starting): tried again


class Ros2Bridge:
    def __init__(self, settings: Ros2BridgeSettings, session: zenoh.Session) -> None:
        self.settings, self.session = settings, session
        self.ros: zenoh.Session | None = session if settings.ros_zenoh is None else None  # run() reaches the robot's
        self.robot_router = "LiftNav's bus" if settings.ros_zenoh is None else "not reached yet"
        self.topics = wire.Topics(settings.mode, settings.domain_id, settings.namespace, settings.distro)
        self.pairing = FramePairing(
            world_frame=settings.world_frame,
            camera_frame=settings.camera_frame,
            tolerance_ns=int(settings.pair_tolerance_ms * 1e6),
            pose_wait_ns=int(settings.pose_wait_ms * 1e6),
        )
        self.counters = BusCounters()
        self.received: Counter = Counter()
        self.malformed: Counter = Counter()
        self.published: Counter = Counter()
        self.instance_labels: dict[int, str] = {}
        self.newest_stamp_ns = 0
        self.frames_out = 0
        self.camera_z_m: float | None = None
        self.robot_map = None
        self._map_lock = threading.Lock()
        self._need_full_map = threading.Event()
        self._sequence: Counter = Counter()
        self._gids: dict[str, bytes] = {}
        robot = settings.robot_id
        self._rgbd = declare_publisher(session, keys.rgbd(robot))
        self._pose = declare_publisher(session, keys.pose(robot))
        self._corrections = declare_publisher(session, keys.pose_corrections(robot))
        self.jumps = MapOdomJumps(JumpParams(jump_m=settings.jump_m, jump_deg=settings.jump_deg))
        self._forwarded: deque[tuple[int, int, np.ndarray]] = deque(maxlen=FORWARDED_KEPT)  # since the last jump
        self._jump_lock = threading.Lock()
        self.corrections_out = 0
        self.action: NavigateToObjectServer | None = None
        self._objects3d = None  # rmw_zenoh: a publisher with a cache of the last (TRANSIENT_LOCAL)

    # ROS -> LiftNav

    def _on_ros(self, topic: str, msgtype: str, handle):
        def on_sample(sample: zenoh.Sample) -> None:
            if self.settings.mode == "rmw_zenoh" and sample.attachment is not None:
                try:
                    wire.parse_attachment(sample.attachment.to_bytes())
                except ValueError as error:
                    self.malformed[topic] += 1
                    log.warning("a sample on %s has a bad attachment (%s); dropped", topic, error)
                    return
            try:
                message = ROS2.deserialize_cdr(sample.payload.to_bytes(), msgtype)
                handle(message)
            except Exception as error:  # a bad sample must never kill the bridge
                self.malformed[topic] += 1
                log.warning("a %s sample on %s does not decode (%s: %s); dropped", msgtype, topic,
                            type(error).__name__, error)  # fmt: skip
                return
            self.received[topic] += 1
            header = getattr(message, "header", None)
            if header is not None and topic != self.settings.tf_static_topic:
                self.newest_stamp_ns = max(self.newest_stamp_ns, header.stamp.sec * 10**9 + header.stamp.nanosec)
            self._forward_ready()

        key = self.topics.subscription_key(topic, msgtype)
        if topic == self.settings.tf_static_topic and self.settings.mode == "rmw_zenoh":
            # TRANSIENT_LOCAL: rmw_zenoh publishes it through a zenoh-ext advanced publisher with a
            # cache; asking for its history gets the transforms published before the bridge started
            from zenoh.ext import HistoryConfig, declare_advanced_subscriber

            return declare_advanced_subscriber(
                self.ros, key, on_sample, history=HistoryConfig(detect_late_publishers=True)
            )
        return self.ros.declare_subscriber(key, on_sample)

    def _on_instance_labels(self, message) -> None:
        self.instance_labels = {int(k): str(v) for k, v in json.loads(message.data).items()}

    def _forward_ready(self) -> None:
        for frame in self.pairing.ready(self.newest_stamp_ns):
            message = RGBDFrame(
                robot_id=self.settings.robot_id,
                frame_id=self.frames_out,
                stamp_ns=frame.stamp_ns,
                world_from_camera=frame.world_from_camera.tolist(),
                intrinsics=frame.intrinsics,
                color_encoding=frame.color_encoding,
                color=frame.color,
                depth_png=frame.depth_png,
                depth_scale_per_m=DEPTH_PNG_UNITS_PER_M,
                instance_png=frame.instance_png,
                instance_labels=self.instance_labels if frame.instance_png is not None else {},
            )
            self._rgbd.put(message.encode())
            pose = RobotPose(robot_id=self.settings.robot_id, stamp_ns=frame.stamp_ns,
                             world_from_base=frame.world_from_camera.tolist())  # fmt: skip
            self._pose.put(pose.encode())
            self._forwarded.append((self.frames_out, frame.stamp_ns, frame.world_from_camera))
            self.frames_out += 1
            self.camera_z_m = float(frame.world_from_camera[2, 3])

    def _on_tf(self, message) -> None:
        """Moving transforms into the tree; a jump of world -> odom corrects the frames forwarded
        since the last one (liftnav/ros/map_odom.py) on `<robot>/pose/corrections`."""
        self.pairing.add_transforms(message, static=False)
        world, odom = self.settings.world_frame.lstrip("/"), self.settings.odom_frame.lstrip("/")
        if not odom:
            return
        for t in message.transforms:
            if t.header.frame_id.lstrip("/") != world or t.child_frame_id.lstrip("/") != odom:
                continue
            with self._jump_lock:
                jump = self.jumps.add(stamp_ns(t.header), matrix_of(t.transform))
                if jump is None:
                    continue
                corrections = corrections_for(jump, list(self._forwarded))
                kept = [f for f in self._forwarded if f[1] >= jump.stamp_ns]
                self._forwarded.clear()
                self._forwarded.extend(kept)
            if corrections:
                message_out = PoseCorrections(robot_id=self.settings.robot_id, stamp_ns=jump.stamp_ns,
                                              reason=f"{world} -> {odom} jumped {jump.shift_m:.3f} m",
                                              corrections=corrections)  # fmt: skip
                self._corrections.put(message_out.encode())
                self.corrections_out += 1
            log.info("%s -> %s jumped %.3f m at %.3f s: %d frames forwarded since the last jump corrected", world,
                     odom, jump.shift_m, jump.stamp_ns / 1e9, len(corrections))  # fmt: skip

    def _on_keyframe_path(self, message) -> None:
        """A SLAM system's corrected keyframe poses (of base_frame, in the path's frame): each
        keyframe's camera pose a correction of the frame at its stamp."""
        s = self.settings
        corrections, unplaced = [], 0
        for pose in message.poses:
            stamp = stamp_ns(pose.header)
            try:
                world_from_path = self.pairing.lookup(s.world_frame, message.header.frame_id or s.world_frame, stamp)
                base_from_camera = self.pairing.lookup(s.base_frame, s.camera_frame, stamp)
            except LookupError as error:
                unplaced += 1
                self.pairing.last_pose_error = str(error)
                continue
            camera = world_from_path @ matrix_of(pose.pose) @ base_from_camera
            corrections.append(PoseCorrection(stamp_ns=stamp, world_from_camera=camera.tolist()))
        if unplaced:
            log.warning("%d of %d keyframe poses on %s could not be placed (%s); the rest are sent",
                        unplaced, len(message.poses), s.keyframe_path_topic, self.pairing.last_pose_error)  # fmt: skip
        if corrections:
            out = PoseCorrections(robot_id=s.robot_id, stamp_ns=stamp_ns(message.header),
                                  reason=f"{s.keyframe_path_topic}: {len(corrections)} keyframes",
                                  corrections=corrections)  # fmt: skip
            self._corrections.put(out.encode())
            self.corrections_out += 1

    # LiftNav -> ROS

    def _publish_ros(self, topic: str, msgtype: str, message, publisher=None) -> None:
        payload = bytes(ROS2.serialize_cdr(message, msgtype))
        key = self.topics.publication_key(topic, msgtype)
        if self.settings.mode == "rmw_zenoh":
            gid = self._gids.setdefault(topic, wire.new_gid())
            self._sequence[topic] += 1
            attachment = wire.attachment(self._sequence[topic], time.time_ns(), gid)
            if publisher is not None:
                publisher.put(payload, attachment=attachment)
            else:
                self.ros.put(key, payload, attachment=attachment, congestion_control=DELIVER)
        else:
            self.ros.put(key, payload, congestion_control=DELIVER)
        self.published[topic] += 1

    def _on_trajectory(self, _key: str, trajectory: Trajectory) -> None:
        path = to_ros.path(trajectory, self.settings.world_frame, time.time_ns())
        self._publish_ros(self.settings.path_topic, to_ros.PATH, path)

    def _on_objects(self, _key: str, objects: ObjectList) -> None:
        now = time.time_ns()
        self._publish_ros(self.settings.objects_topic, to_ros.MARKERS,
                          to_ros.markers(objects, self.settings.world_frame, now))  # fmt: skip
        if self.settings.objects3d_topic:
            detections = to_ros.detections_3d(objects, self.settings.world_frame, now)
            self._publish_ros(self.settings.objects3d_topic, to_ros.DETECTIONS_3D, detections, self._objects3d)

    def _on_map(self, _key: str, message: MapSlices) -> None:
        with self._map_lock:
            updated = apply_slices(self.robot_map, message)
            if updated is None:
                self._need_full_map.set()  # a partial update of a map we do not hold yet: ask for it
                return
            self.robot_map = updated
        self._publish_map()

    def _publish_map(self) -> None:
        with self._map_lock:
            robot_map = self.robot_map
        if robot_map is None:
            return
        z_m = self.settings.map_slice_z_m
        if z_m is None:
            z_m = self.camera_z_m if self.camera_z_m is not None else float(robot_map.origin_world_m[2])
        grid = to_ros.occupancy_grid(robot_map, z_m, self.settings.world_frame, time.time_ns())
        self._publish_ros(self.settings.map_topic, to_ros.GRID, grid)

    def _fetch_full_map(self) -> None:
        self._need_full_map.clear()
        for reply in self.session.get(keys.map_slices(self.settings.robot_id), timeout=MAP_QUERY_TIMEOUT_S):
            if reply.ok is None:
                continue
            try:
                message = MapSlices.decode(reply.ok.payload.to_bytes())
            except ValueError:
                log.warning("the mapper's full map did not decode")
                continue
            with self._map_lock:
                self.robot_map = apply_slices(None, message)
            self._publish_map()

    def describe(self) -> dict:
        return {
            "robot_id": self.settings.robot_id,
            "robot_router": self.robot_router,
            "mode": self.settings.mode,
            "domain_id": self.settings.domain_id,
            "received": dict(self.received),
            "malformed": dict(self.malformed),
            "frames_out": self.frames_out,
            "map_odom_jumps": self.jumps.jumps,
            "pose_corrections_out": self.corrections_out,
            "frames_dropped": dict(self.pairing.dropped),
            "last_pose_error": self.pairing.last_pose_error,
            "published_to_ros": dict(self.published),
            "navigate_to_object": None if self.action is None else self.action.describe(),
            "bus": self.counters.as_dict(),
        }

    def _reach_robot(self, stop: threading.Event) -> zenoh.Session | None:
        """The session on the robot's own router, tried every ROBOT_RETRY_S until it opens (a robot
        is often switched on after LiftNav); None when stopped first."""
        endpoints, said = self.settings.ros_zenoh.connect, False
        while not stop.is_set():
            try:
                session = open_session(self.settings.ros_zenoh)
            except zenoh.ZError as exc:
                self.robot_router = f"not reachable at {', '.join(endpoints)}: {str(exc).split('  at ')[0]}"
                if not said:
                    log.warning("the robot's Zenoh router is not reachable at %s (%s): is the robot on, and its router "
                                "listening there (ROS2BRIDGE_ROS_ZENOH__CONNECT)? Trying again every %.0f s",
                                ", ".join(endpoints), self.robot_router, ROBOT_RETRY_S)  # fmt: skip
                    said = True
                stop.wait(ROBOT_RETRY_S)
                continue
            self.robot_router = f"connected to {', '.join(endpoints)}"
            log.info("reached the robot's Zenoh router at %s", ", ".join(endpoints))
            return session
        return None

    def run(self, stop: threading.Event) -> None:
        presence = [
            declare_status(self.session, "ros2bridge", self.describe),  # says whether the robot is reached
            declare_presence(self.session, "ros2bridge"),
        ]
        try:
            if self.ros is None:
                self.ros = self._reach_robot(stop)
            if self.ros is not None:
                self._bridge(stop)
        finally:
            for entity in presence:
                entity.undeclare()
            if self.ros is not None and self.ros is not self.session:
                self.ros.close()

    def _bridge(self, stop: threading.Event) -> None:
        s, robot = self.settings, self.settings.robot_id
        pairing = self.pairing
        colour_type = COMPRESSED if s.rgb_compressed else IMAGE
        ros_in = [
            (s.rgb_topic, colour_type, pairing.add_colour),
            (s.depth_topic, IMAGE, pairing.add_depth),
            (s.camera_info_topic, "sensor_msgs/msg/CameraInfo", pairing.add_camera_info),
            (s.tf_static_topic, "tf2_msgs/msg/TFMessage", lambda m: pairing.add_transforms(m, static=True)),
        ]
        if s.odom_topic:
            ros_in.append((s.odom_topic, "nav_msgs/msg/Odometry", pairing.add_odometry))
        else:
            ros_in.append((s.tf_topic, "tf2_msgs/msg/TFMessage", self._on_tf))
        if s.keyframe_path_topic:
            ros_in.append((s.keyframe_path_topic, "nav_msgs/msg/Path", self._on_keyframe_path))
        if s.sim_instance_topic:
            ros_in += [
                (s.sim_instance_topic, IMAGE, pairing.add_instance),
                (s.sim_instance_labels_topic, "std_msgs/msg/String", self._on_instance_labels),
            ]
        declared = [self._on_ros(topic, msgtype, handle) for topic, msgtype, handle in ros_in]
        graph = wire.Graph(self.topics, zid=str(self.ros.info.zid())) if s.mode == "rmw_zenoh" else None
        if s.objects3d_topic and graph is not None:  # latched: a late subscriber asks for the last
            key = self.topics.publication_key(s.objects3d_topic, to_ros.DETECTIONS_3D)
            self._objects3d = wire.latched_publisher(self.ros, key)
            declared.append(self._objects3d)
        if s.action_name:
            self.action = NavigateToObjectServer(
                self.ros, self.session, self.topics, robot, s.action_name, s.world_frame
            )
            declared += self.action.declare(graph)
        declared += [
            subscribe(self.session, keys.trajectory(robot), Trajectory, self._on_trajectory, self.counters),
            subscribe(self.session, keys.objects(robot), ObjectList, self._on_objects, self.counters),
            subscribe(self.session, keys.map_slices(robot), MapSlices, self._on_map, self.counters),
        ]
        if graph is not None:  # so that `ros2 node list` / `ros2 topic list` see the bridge
            graph.node_token()
            for topic, msgtype, _ in ros_in:
                graph.endpoint_token("MS", topic, msgtype)
            for topic, msgtype in ((s.path_topic, to_ros.PATH), (s.objects_topic, to_ros.MARKERS),
                                   (s.map_topic, to_ros.GRID)):  # fmt: skip
                graph.endpoint_token("MP", topic, msgtype)
            if s.objects3d_topic:
                graph.endpoint_token("MP", s.objects3d_topic, to_ros.DETECTIONS_3D, qos=wire.LATCHED_QOS)
            declared += [self.ros.liveliness().declare_token(token) for token in graph.tokens]
        log.info(
            "ros2bridge for %s ready: %s, domain %d, colour %s, depth %s, poses %s -> %s from %s",
            robot, s.mode, s.domain_id, s.rgb_topic, s.depth_topic, s.world_frame, s.camera_frame or "(image frame)",
            s.odom_topic or s.tf_topic,
        )  # fmt: skip
        try:
            while not stop.wait(0.2):
                if self._need_full_map.is_set():
                    self._fetch_full_map()
        finally:
            if self.action is not None:
                self.action.close()
            for entity in declared:
                entity.undeclare()
