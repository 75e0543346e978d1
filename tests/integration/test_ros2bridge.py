"""A ROS 2 robot through the bridge, with bytes made here independently of the bridge's encoder
(rosbags' serialiser for the CDR, plain zenoh-python with rmw_zenoh's 33-byte attachment): the
demo world's frames as Image / CameraInfo / TF samples become a map and a registry; after "go to
the tv" a nav_msgs/Path arrives on its ROS key, decodes, and its poses are the REST trajectory.
In rmw_zenoh mode and in zenoh-bridge-ros2dds mode."""

import json
import os
import struct
import threading

import numpy as np
import pytest
import zenoh
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from liftnav.images import decode_rgb, decode_uint16_png
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import MapperProgress
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.stack import SERVICES, free_tcp_ports
from tests.stack_fixture import go_to_the, running_stack, statuses, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"
STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
START_NS = 1_750_000_000_000_000_000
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


def publish_frame(ros: RosPublisher, frame, ns: int) -> None:
    pose = np.asarray(frame.world_from_camera)
    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    transform = T["geometry_msgs/msg/TransformStamped"](
        header=header(ns, "map"), child_frame_id="camera_color_optical_frame",
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=pose[0, 3], y=pose[1, 3], z=pose[2, 3]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        ),
    )  # fmt: skip
    ros.put("/tf", "tf2_msgs/msg/TFMessage", T["tf2_msgs/msg/TFMessage"](transforms=[transform]), ns)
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


@pytest.mark.parametrize("mode", ["rmw_zenoh", "ros2dds"])
def test_a_ros2_robot_maps_lifts_and_gets_its_path_back(tmp_path, demo_dataset, mode):
    env = world_service_env("demo") | {"ros2bridge": {"ROS2BRIDGE_MODE": mode}}
    port = free_tcp_ports(1)[0]
    with running_stack(tmp_path, (*SERVICES, "ros2bridge"), robot_id=ROBOT, http_port=port, service_env=env) as stack:
        session = stack.session
        until(lambda: "ros2bridge" in statuses(session), 20, "the bridge's status")
        ros = RosPublisher(session, mode)
        path_key = "liftnav/path" if mode == "ros2dds" else "0/liftnav/path/nav_msgs::msg::dds_::Path_/*"
        paths, grids, lock = [], [], threading.Lock()

        def keep(into):
            def on_sample(sample):
                with lock:
                    into.append((sample.payload.to_bytes(), sample.attachment and sample.attachment.to_bytes()))

            return on_sample

        grid_key = "liftnav/map" if mode == "ros2dds" else "0/liftnav/map/nav_msgs::msg::dds_::OccupancyGrid_/*"
        subscribers = [
            session.declare_subscriber(path_key, keep(paths)),
            session.declare_subscriber(grid_key, keep(grids)),
        ]
        labels = json.dumps({str(k): v for k, v in open_dataset(demo_dataset)[0].instance_labels.items()})
        ros.put("/liftnav/sim/instance_labels", "std_msgs/msg/String", T["std_msgs/msg/String"](data=labels), START_NS)
        ros.session.put(ros.key("/camera/color/image_raw", "sensor_msgs/msg/Image"), b"\x00\x01\x00\x00garbage")
        progress = MapperProgress(session, ROBOT)
        try:
            for i, frame in enumerate(open_dataset(demo_dataset, up_axis="z")):
                publish_frame(ros, frame, START_NS + i * 100_000_000)
                if not progress.wait_for(i, timeout_s=20):
                    raise AssertionError(
                        f"the mapper never fused frame {i}; the bridge: {statuses(session)['ros2bridge']}"
                    )
        finally:
            progress.close()
        bridge = statuses(session)["ros2bridge"]
        assert bridge["frames_out"] == 120 and bridge["malformed"] == {"/camera/color/image_raw": 1}, bridge
        with stack.client(timeout=30.0) as client:
            goal = go_to_the(client, "tv", robot_id=ROBOT)
        assert goal["status"] == "handed_over", goal
        until(lambda: paths, 10, "a nav_msgs/Path on the robot's ROS key")
        if mode == "rmw_zenoh":
            tokens = [str(r.ok.key_expr) for r in session.liveliness().get("@ros2_lv/0/**", timeout=2) if r.ok]
        for subscriber in subscribers:
            subscriber.undeclare()
    payload, attachment = paths[-1]
    path = STORE.deserialize_cdr(payload, "nav_msgs/msg/Path")
    points = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses])
    np.testing.assert_allclose(points, goal["trajectory"]["points"], atol=1e-9)
    assert path.header.frame_id == "map"
    if mode == "rmw_zenoh":
        assert len(attachment) == 33 and attachment[16] == 16
        assert any("/MP/" in t and "%liftnav%path" in t and "nav_msgs::msg::dds_::Path_" in t for t in tokens), tokens
        assert any("/NN/" in t for t in tokens)
    else:
        assert attachment is None
    grid = STORE.deserialize_cdr(grids[-1][0], "nav_msgs/msg/OccupancyGrid")
    assert grid.info.width * grid.info.height == len(grid.data) and {0, 100} <= set(np.unique(grid.data).tolist())
