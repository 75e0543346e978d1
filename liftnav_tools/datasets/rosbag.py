"""ROS bags as datasets: ROS 1 `.bag`, rosbag2 folders (sqlite3 or MCAP) and bare `.mcap` files,
read with rosbags (no ROS needed).

Topics are the ones named (BagTopics: `--rgb`, `--depth`, `--camera-info`, `--odom`), else found
by message type: colour is a sensor_msgs/Image or CompressedImage whose topic does not say depth,
depth an Image whose topic says depth, the camera info the CameraInfo beside the colour topic.
Poses come from /tf and /tf_static (world frame -> the colour image's frame_id) or, with
`--odom`, from nav_msgs/Odometry composed with the static tf from its child frame to the camera.
A SLAM system's map -> odom jumps in /tf (world frame -> `odom_frame`, a loop closed) revise
the poses of the frames since the jump before (liftnav/ros/map_odom.py): the first frame at a jump
carries them (DatasetFrame.corrections), and `liftnav play` publishes them as the ROS 2 bridge
does. Colour and depth are paired by header stamp, nearest within the tolerance; a colour frame
without depth or pose near it is skipped, counted and logged. The bag is read once, up front
(a progress bar), keeping each frame compressed. Depth is handed on in millimetres.
"""

import bisect
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from liftnav.images import encode_png
from liftnav.messages import CameraIntrinsics
from liftnav.ros.images import DEPTH_PNG_UNITS_PER_M, colour_bytes, depth_m, depth_png, intrinsics_of, mono16
from liftnav.ros.map_odom import MapOdomJumps, corrections_for
from liftnav.ros.messages import matrix_of, stamp_ns
from liftnav.ros.tf_tree import TfTree
from liftnav.stamps import nearest_stamp
from liftnav_tools.datasets.calibration import NO_OVERRIDES, CameraOverrides, read_intrinsics_file
from liftnav_tools.datasets.frame import DatasetFrame

log = logging.getLogger(__name__)

IMAGE, COMPRESSED = "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"
CAMERA_INFO, TF_MESSAGE, ODOMETRY = "sensor_msgs/msg/CameraInfo", "tf2_msgs/msg/TFMessage", "nav_msgs/msg/Odometry"
INSTANCE_TOPIC, INSTANCE_LABELS_TOPIC = "/liftnav/sim/instance", "/liftnav/sim/instance_labels"


def is_bag(path: Path) -> bool:
    path = Path(path)
    return (path.is_file() and path.suffix in (".bag", ".mcap", ".db3")) or (path / "metadata.yaml").is_file()


@dataclass(frozen=True)
class BagTopics:
    rgb: str = ""  # "" for each: found by message type
    depth: str = ""
    camera_info: str = ""
    odom: str = ""  # poses from this Odometry topic instead of /tf
    world_frame: str = "map"
    camera_frame: str = ""  # "" : the colour image's header.frame_id
    odom_frame: str = "odom"  # world -> this in /tf jumping: a loop closed ("" : not watched)
    tolerance_ms: float = 20.0


DEFAULT_TOPICS = BagTopics()


@dataclass
class _Frame:
    stamp_ns: int
    colour: bytes
    colour_encoding: str
    depth_png: bytes
    world_from_camera: np.ndarray
    instance_png: bytes | None


MATTERS = (IMAGE, COMPRESSED, CAMERA_INFO, TF_MESSAGE, ODOMETRY)  # the types a recording is read from


def _listing(connections) -> str:
    """The topics of the types LiftNav reads (images, camera info, tf, odometry), and how many others."""
    matter = sorted((c for c in connections if c.msgtype in MATTERS), key=lambda c: c.topic)
    listed = "; ".join(f"{c.topic} ({c.msgtype}, {c.msgcount})" for c in matter) or "none of images, tf or odometry"
    others = len(connections) - len(matter)
    return listed + (f" (and {others} topics of other types)" if others else "")


def _pick(connections, name: str, what: str, types: tuple[str, ...], prefer) -> object:
    if name:
        named = [c for c in connections if c.topic == name]
        if not named:
            raise ValueError(f"the bag has no topic {name!r} for {what}; its topics: {_listing(connections)}")
        if named[0].msgtype not in types:
            raise ValueError(f"{name} is {named[0].msgtype}, not {' or '.join(types)} ({what})")
        return named[0]
    found = sorted(
        (c for c in connections if c.msgtype in types and prefer(c.topic) and c.msgcount), key=lambda c: -c.msgcount
    )
    if not found:
        raise ValueError(
            f"the bag has no {what} topic ({' or '.join(types)}) holding messages; name it with the option, "
            f"or record it. "
            f"Its topics: {_listing(connections)}"
        )
    if len(found) > 1:
        log.warning("several %s topics (%s): using %s", what, ", ".join(c.topic for c in found), found[0].topic)
    return found[0]


def _may_be_colour(topic: str) -> bool:
    return "depth" not in topic.lower() and not topic.startswith("/liftnav/sim/")


class BagDataset:
    def __init__(self, path: Path, camera: CameraOverrides = NO_OVERRIDES, topics: BagTopics = DEFAULT_TOPICS) -> None:
        from rosbags.highlevel import AnyReader

        self.root = Path(path)
        tolerance_ns = int(topics.tolerance_ms * 1e6)
        with AnyReader([self.root]) as reader:
            connections = reader.connections
            colour = _pick(connections, topics.rgb, "colour", (IMAGE, COMPRESSED), _may_be_colour)
            depth = _pick(connections, topics.depth, "depth", (IMAGE,), lambda t: "depth" in t.lower())
            namespace = colour.topic.rsplit("/image", 1)[0]
            info = _pick(
                connections, topics.camera_info, "camera info", (CAMERA_INFO,), lambda t: t.startswith(namespace)
            )
            if topics.odom:
                odom = [_pick(connections, topics.odom, "odometry", (ODOMETRY,), lambda t: True)]
            else:
                odom = []
            tf = [c for c in connections if c.msgtype == TF_MESSAGE and c.topic in ("/tf", "/tf_static")]
            if not tf and not odom:
                raise ValueError(
                    f"the bag has neither /tf nor an --odom topic for the poses; its topics: {_listing(connections)}"
                )
            extra = [c for c in connections if c.topic in (INSTANCE_TOPIC, INSTANCE_LABELS_TOPIC)]
            chosen = [colour, depth, info, *odom, *tf, *extra]
            colours, depths, instances, infos, map_odom = [], [], [], [], []
            self.tf, self.instance_labels = TfTree(), {}
            total = sum(c.msgcount for c in chosen)
            for connection, _, raw in tqdm(
                reader.messages(connections=chosen), total=total, desc=f"reading {self.root.name}", unit="msg"
            ):
                message = reader.deserialize(raw, connection.msgtype)
                if connection is colour:
                    colours.append(self._colour(message))
                elif connection is depth:
                    depths.append((stamp_ns(message.header), message))
                elif connection is info:
                    infos.append(message)
                elif connection.msgtype == TF_MESSAGE:
                    for t in message.transforms:
                        if (topics.odom_frame and t.header.frame_id.lstrip("/") == topics.world_frame
                                and t.child_frame_id.lstrip("/") == topics.odom_frame):  # fmt: skip
                            map_odom.append((stamp_ns(t.header), matrix_of(t.transform)))
                        self.tf.add(t.header.frame_id, t.child_frame_id, stamp_ns(t.header), matrix_of(t.transform),
                                    static=connection.topic == "/tf_static")  # fmt: skip
                elif connection.msgtype == ODOMETRY:
                    self.tf.add(topics.world_frame, message.child_frame_id, stamp_ns(message.header),
                                matrix_of(message.pose.pose), static=False)  # fmt: skip
                elif connection.topic == INSTANCE_TOPIC:
                    instances.append((stamp_ns(message.header), message))
                elif connection.topic == INSTANCE_LABELS_TOPIC:
                    import json

                    self.instance_labels = {int(k): str(v) for k, v in json.loads(message.data).items()}
        if not colours:
            raise ValueError(f"{colour.topic} holds no message")
        if not infos:
            raise ValueError(f"{info.topic} holds no message: the camera's intrinsics are needed")
        self.intrinsics = self._intrinsics(infos[0], camera)
        self.depth_scale_per_m = DEPTH_PNG_UNITS_PER_M
        self.depth_units_per_m = camera.depth_scale_per_m  # 16UC1 in other units than mm: --depth-scale
        self.camera_frame = topics.camera_frame or colours[0][3]
        self._frames = self._paired(colours, depths, instances, topics.world_frame, tolerance_ns)
        self._corrections = self._jumps(map_odom)
        log.info(
            "%s: %d frames from %s and %s, poses %s -> %s from %s",
            self.root, len(self._frames), colour.topic, depth.topic, topics.world_frame, self.camera_frame,
            topics.odom or "/tf",
        )  # fmt: skip

    @staticmethod
    def _colour(message) -> tuple[int, bytes, str, str]:
        """(stamp, encoded bytes, jpeg/png, frame_id): compressed images kept as they are."""
        encoding, data = colour_bytes(message)
        return stamp_ns(message.header), data, encoding, message.header.frame_id

    @staticmethod
    def _intrinsics(info, camera: CameraOverrides) -> CameraIntrinsics:
        if camera.intrinsics_file is not None:
            return read_intrinsics_file(camera.intrinsics_file)[0]
        try:
            return intrinsics_of(info)
        except ValueError as error:
            raise ValueError(f"{error}; give --intrinsics FILE") from None

    def _depth_png(self, message) -> bytes:
        if message.encoding.lower() in ("16uc1", "mono16") and self.depth_units_per_m:
            return depth_png(depth_m(message) * 1000.0 / self.depth_units_per_m)
        return depth_png(depth_m(message))

    def _paired(self, colours, depths, instances, world_frame: str, tolerance_ns: int) -> list[_Frame]:
        depth_stamps = np.array([s for s, _ in depths], np.int64)
        instance_stamps = np.array([s for s, _ in instances], np.int64)
        frames, no_depth, no_pose = [], 0, 0
        last_error = ""
        for stamp, data, encoding, _ in sorted(colours, key=lambda c: c[0]):
            k = nearest_stamp(depth_stamps, stamp, tolerance_ns)
            if k is None:
                no_depth += 1
                continue
            try:
                world_from_camera = self.tf.lookup(world_frame, self.camera_frame, stamp, tolerance_ns)
            except LookupError as error:
                no_pose += 1
                last_error = str(error)
                continue
            j = nearest_stamp(instance_stamps, stamp, tolerance_ns)
            instance_png = None if j is None else encode_png(mono16(instances[j][1]))
            frames.append(_Frame(stamp, data, encoding, self._depth_png(depths[k][1]), world_from_camera, instance_png))
        if no_depth or no_pose:
            log.warning(
                "%s: %d colour frames skipped with no depth within %d ms, %d with no pose%s",
                self.root, no_depth, tolerance_ns // 1_000_000, no_pose, f" ({last_error})" if last_error else "",
            )  # fmt: skip
        if not frames:
            raise ValueError(
                f"{self.root}: no colour frame has both a depth image within {tolerance_ns / 1e6:.0f} ms and a pose "
                f"({no_depth} without depth, {no_pose} without pose{': ' + last_error if last_error else ''})"
            )
        return frames

    def _jumps(self, map_odom: list[tuple[int, np.ndarray]]) -> dict[int, tuple[tuple[int, np.ndarray], ...]]:
        """{the index of the first frame at or after a map -> odom jump: the corrected poses it carries}."""
        jumps, carried = MapOdomJumps(), {}
        stamps = [f.stamp_ns for f in self._frames]
        played = [(i, f.stamp_ns, f.world_from_camera) for i, f in enumerate(self._frames)]
        for stamp, matrix in sorted(map_odom, key=lambda sample: sample[0]):
            jump = jumps.add(stamp, matrix)
            if jump is None:
                continue
            after = bisect.bisect_left(stamps, jump.stamp_ns)
            corrections = corrections_for(jump, played)
            if corrections and after < len(self._frames):
                carried[after] = tuple((c.frame_id, np.asarray(c.world_from_camera)) for c in corrections)
                log.info("%s: map -> odom jumps %.3f m at %.3f s: %d frames before it corrected when frame %d plays",
                         self.root, jump.shift_m, jump.stamp_ns / 1e9, len(corrections), after)  # fmt: skip
        return carried

    def __len__(self) -> int:
        return len(self._frames)

    def __getitem__(self, index: int) -> DatasetFrame:
        frame = self._frames[index]
        return DatasetFrame(
            frame_id=index,
            world_from_camera=frame.world_from_camera,
            intrinsics=self.intrinsics,
            color_encoding=frame.colour_encoding,
            color=frame.colour,
            depth_png=frame.depth_png,
            depth_scale_per_m=self.depth_scale_per_m,
            instance_png=frame.instance_png,
            instance_labels=self.instance_labels,
            corrections=self._corrections.get(index, ()),
        )

    def __iter__(self):
        for index in range(len(self)):
            yield self[index]
