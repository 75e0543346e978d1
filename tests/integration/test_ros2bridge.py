"""A ROS 2 robot through the bridge, with bytes made here independently of the bridge's encoder
(rosbags' serialiser for the CDR, plain zenoh-python with rmw_zenoh's 33-byte attachment): the
demo world's frames as Image / CameraInfo / TF samples become a map and a registry; after "go to
the tv" a nav_msgs/Path arrives on its ROS key, decodes, and its poses are the REST trajectory.
In rmw_zenoh mode and in zenoh-bridge-ros2dds mode."""

import json
import threading

import numpy as np
import pytest

from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import MapperProgress
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.stack import SERVICES, free_tcp_ports
from tests.ros_robot import START_NS, STORE, RosPublisher, T, publish_frame
from tests.stack_fixture import go_to_the, running_stack, statuses, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"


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
