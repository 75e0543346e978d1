"""The bridge's wire format against rmw_zenoh's description, and /tf_static published before the
bridge starts (TRANSIENT_LOCAL: a zenoh-ext advanced publisher with a cache) still reaching it."""

import struct
import threading
import time

import numpy as np
import pytest
import zenoh
from rosbags.typesys import Stores, get_typestore
from zenoh.ext import CacheConfig, declare_advanced_publisher

from liftnav.bus import ZenohSettings, make_config
from services.ros2bridge import wire
from services.ros2bridge.service import Ros2Bridge
from services.ros2bridge.settings import Ros2BridgeSettings

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types


def test_keys_attachment_and_graph_tokens_follow_rmw_zenoh():
    topics = wire.Topics("rmw_zenoh", domain_id=3, namespace="/robot7", distro="jazzy")
    assert topics.publication_key("/liftnav/path", "nav_msgs/msg/Path") == (
        f"3/robot7/liftnav/path/nav_msgs::msg::dds_::Path_/{STORE.hash_rihs01('nav_msgs/msg/Path')}"
    )
    assert topics.subscription_key("/tf", "tf2_msgs/msg/TFMessage") == "3/robot7/tf/tf2_msgs::msg::dds_::TFMessage_/*"
    humble = wire.Topics("rmw_zenoh", distro="humble")
    assert humble.publication_key("/a", "std_msgs/msg/String").endswith(
        "/std_msgs::msg::dds_::String_/TypeHashNotSupported"
    )
    assert wire.type_hash("std_msgs/msg/String", "jazzy").startswith("RIHS01_df668c74")  # rmw_zenoh's design doc
    dds = wire.Topics("ros2dds", namespace="/bot")
    assert dds.subscription_key("/camera/color/image_raw", "sensor_msgs/msg/Image") == "bot/camera/color/image_raw"
    gid = bytes(range(16))
    packed = wire.attachment(42, 1_700_000_000_123, gid)
    assert packed == struct.pack("<qqB", 42, 1_700_000_000_123, 16) + gid and len(packed) == 33
    assert wire.parse_attachment(packed) == (42, 1_700_000_000_123, gid)
    with pytest.raises(ValueError, match="33 bytes, not 8"):
        wire.parse_attachment(b"\x00" * 8)
    graph = wire.Graph(topics, zid="abc123")
    assert graph.node_token() == "@ros2_lv/3/abc123/0/0/NN/%/%robot7/liftnav_bridge"
    token = graph.endpoint_token("MP", "/liftnav/path", "nav_msgs/msg/Path")
    assert token.startswith(
        "@ros2_lv/3/abc123/0/1/MP/%/%robot7/liftnav_bridge/%robot7%liftnav%path/nav_msgs::msg::dds_::Path_/RIHS01_"
    )
    zenoh.KeyExpr(token)  # a valid key expression


def _transform(parent: str, child: str, xyz):
    stamp = T["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
    return T["geometry_msgs/msg/TransformStamped"](
        header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](*xyz),
                                                   rotation=T["geometry_msgs/msg/Quaternion"](0, 0, 0, 1)),
    )  # fmt: skip


def test_tf_static_published_before_the_bridge_starts_reaches_it():
    config = make_config(ZenohSettings())
    config.insert_json5("timestamping/enabled", "true")  # an advanced publisher's cache needs it, as rmw_zenoh sets it
    session = zenoh.open(config)
    stop = threading.Event()
    try:
        key = "0/tf_static/tf2_msgs::msg::dds_::TFMessage_/" + STORE.hash_rihs01("tf2_msgs/msg/TFMessage")
        publisher = declare_advanced_publisher(session, key, cache=CacheConfig(max_samples=1), publisher_detection=True)
        message = T["tf2_msgs/msg/TFMessage"](transforms=[
            _transform("map", "base_link", (1.0, 2.0, 0.0)),
            _transform("base_link", "camera_color_optical_frame", (0.1, 0.0, 1.2)),
        ])  # fmt: skip
        attachment = wire.attachment(1, time.time_ns(), bytes(16))
        publisher.put(bytes(STORE.serialize_cdr(message, "tf2_msgs/msg/TFMessage")), attachment=attachment)
        time.sleep(0.2)  # published, and nobody listening yet
        bridge = Ros2Bridge(Ros2BridgeSettings(), session)
        runner = threading.Thread(target=bridge.run, args=(stop,))
        runner.start()
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not bridge.received.get("/tf_static"):
            time.sleep(0.05)
        assert bridge.received.get("/tf_static") == 1
        world_from_camera = bridge.pairing.tf.lookup("map", "camera_color_optical_frame", 5 * 10**9)
        np.testing.assert_allclose(world_from_camera[:3, 3], [1.1, 2.0, 1.2])
        publisher.undeclare()
    finally:
        stop.set()
        if "runner" in locals():
            runner.join(timeout=5)
        session.close()
