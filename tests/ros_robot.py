"""A ROS 2 robot on Zenoh, as the tests play one: the bytes a ROS 2 node's publishers put there,
made independently of the bridge's encoder (rosbags' serialiser for the CDR, plain zenoh-python
with rmw_zenoh's 33-byte attachment, or zenoh-bridge-ros2dds' plain keys), and a dataset frame as
the Image / CameraInfo / TF samples a RealSense on a Nav2 robot publishes."""

import os
import struct

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from liftnav.images import decode_rgb, decode_uint16_png

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
START_NS = 1_750_000_000_000_000_000  # the robot clock's first frame
RELIABLE = zenoh.CongestionControl.BLOCK  # a RELIABLE ROS publisher's samples are not dropped on the way


class RosPublisher:
    """What a ROS 2 node's publishers put on Zenoh, written from the formats' descriptions."""

    def __init__(self, session, mode: str) -> None:
        self.session, self.mode, self.sequence = session, mode, 0
        self.gid = os.urandom(16)

    def key(self, topic: str, msgtype: str) -> str:
        if self.mode == "ros2dds":
            return topic.lstrip("/")
        package, kind, name = msgtype.split("/")
        return f"0/{topic.lstrip('/')}/{package}::{kind}::dds_::{name}_/{STORE.hash_rihs01(msgtype)}"

    def put(self, topic: str, msgtype: str, message, stamp_ns: int) -> None:
        payload = bytes(STORE.serialize_cdr(message, msgtype))
        assert payload[:4] == b"\x00\x01\x00\x00"  # CDR, little endian
        self.sequence += 1
        if self.mode == "rmw_zenoh":
            attachment = struct.pack("<qqB", self.sequence, stamp_ns, 16) + self.gid
            self.session.put(self.key(topic, msgtype), payload, attachment=attachment, congestion_control=RELIABLE)
        else:
            self.session.put(self.key(topic, msgtype), payload, congestion_control=RELIABLE)


def header(ns: int, frame: str):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                                    frame_id=frame)  # fmt: skip


def image(ns, array: np.ndarray, encoding: str):
    channels = array.shape[2] if array.ndim == 3 else 1
    return T["sensor_msgs/msg/Image"](
        header=header(ns, "camera_color_optical_frame"), height=array.shape[0], width=array.shape[1],
        encoding=encoding, is_bigendian=0, step=array.shape[1] * channels * array.dtype.itemsize,
        data=np.frombuffer(np.ascontiguousarray(array).tobytes(), np.uint8),
    )  # fmt: skip


def transform(ns: int, parent: str, child: str, parent_from_child: np.ndarray):
    """A geometry_msgs/TransformStamped."""
    pose = np.asarray(parent_from_child, float)
    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(ns, parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=pose[0, 3], y=pose[1, 3], z=pose[2, 3]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        ),
    )  # fmt: skip


def publish_frame(ros: RosPublisher, frame, ns: int, transforms=None) -> None:
    """The frame's images and camera info, and /tf: map -> camera at the frame's pose, or the
    transforms given."""
    if transforms is None:
        transforms = [transform(ns, "map", "camera_color_optical_frame", frame.world_from_camera)]
    ros.put("/tf", "tf2_msgs/msg/TFMessage", T["tf2_msgs/msg/TFMessage"](transforms=transforms), ns)
    k = frame.intrinsics.matrix()
    info = T["sensor_msgs/msg/CameraInfo"](
        header=header(ns, "camera_color_optical_frame"), height=frame.intrinsics.height_px,
        width=frame.intrinsics.width_px, distortion_model="plumb_bob", d=np.zeros(5), k=k.reshape(-1),
        r=np.eye(3).reshape(-1), p=np.hstack([k, np.zeros((3, 1))]).reshape(-1), binning_x=0, binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )  # fmt: skip
    ros.put("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", info, ns)
    depth_mm = np.round(decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m * 1000).astype(np.uint16)
    ros.put("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image", image(ns, depth_mm, "16UC1"), ns)
    instance = decode_uint16_png(frame.instance_png)
    ros.put("/liftnav/sim/instance", "sensor_msgs/msg/Image", image(ns, instance, "mono16"), ns)
    ros.put("/camera/color/image_raw", "sensor_msgs/msg/Image", image(ns, decode_rgb(frame.color), "rgb8"), ns)
