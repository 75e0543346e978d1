"""`liftnav up --ros2 ENDPOINT`: a live ROS 2 robot behind its own Zenoh router (rmw_zenoh's),
reached through services/ros2bridge, which waits for a robot switched on after LiftNav. Its state
is the robot's own: the first run starts fresh and says so, maps what the robot streams; stopped
and started again, it resumes that map and says so: after one frame more, the map served is the
whole room the first run mapped. The robot's samples are made by tests/ros_robot.py,
independently of the bridge."""

import os
import time

import httpx
import pytest

from liftnav.bus import open_session
from liftnav.bus_settings import ZenohSettings
from liftnav_tools.datasets import open_dataset
from liftnav_tools.stack import free_tcp_ports
from liftnav_tools.state_layout import LIVE_ROBOT_KEY
from tests.ros_robot import START_NS, RosPublisher, publish_frame
from tests.stack_fixture import liftnav_up, until

pytestmark = pytest.mark.e2e
TOKEN = "the-operators-token-for-a-ros2-robot"
FRAME_STEP = 4  # every 4th of the demo stream's 120 frames: the whole room, in a quarter of the time


def through_stamp_ns(client: httpx.Client) -> int:
    """The robot's newest camera stamp its map has fused (0 until the gateway knows the robot)."""
    try:
        response = client.get("/v1/robots/robot1")
    except httpx.HTTPError:
        return 0
    return (response.status_code == 200 and response.json().get("map_frames_through_stamp_ns")) or 0


def stream_until_fused(ros: RosPublisher, client: httpx.Client, frame, stamp_ns: int, timeout_s: float) -> None:
    """The robot's frame, sent again every 2 s (until the bridge has joined the robot's router, a
    sample reaches no one) until the robot's map has fused it."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        publish_frame(ros, frame, stamp_ns)
        resend_at = time.monotonic() + 2.0
        while time.monotonic() < resend_at:
            if through_stamp_ns(client) >= stamp_ns:
                return
            time.sleep(0.05)
    raise AssertionError(f"the robot's map never fused its frame stamped {stamp_ns} within {timeout_s:.0f} s")


def up_args(robot_endpoint: str, port: int, tmp_path, run: str) -> list[str]:
    return ["--ros2", robot_endpoint, "--port", str(port), "--log-dir", str(tmp_path / run / "logs"),
            "--state-dir", str(tmp_path / "state")]  # fmt: skip


def test_a_live_ros2_robot_keeps_its_own_map_across_runs(tmp_path, demo_dataset):
    robot_port, port = free_tcp_ports(2)
    endpoint = f"tcp/127.0.0.1:{robot_port}"
    env = {**os.environ, "LIFTNAV_TOKEN": TOKEN}
    headers = {"Authorization": f"Bearer {TOKEN}"}
    state = tmp_path / "state" / "robot1" / LIVE_ROBOT_KEY
    frames = open_dataset(demo_dataset, up_axis="z")
    robot = None
    try:
        with liftnav_up(up_args(endpoint, port, tmp_path, "first"), env=env) as first:
            bridge_log = tmp_path / "first" / "logs" / "ros2bridge.log"
            until(lambda: bridge_log.is_file() and "is not reachable at" in bridge_log.read_text(), 60,
                  "the bridge saying the robot is not reachable yet")  # fmt: skip
            # the robot switched on: its own router (rmw_zenoh's zenohd), up across both of LiftNav's runs
            robot = open_session(ZenohSettings(mode="router", listen=[endpoint]))
            ros = RosPublisher(robot, "rmw_zenoh")
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=5) as client:
                for i in range(0, len(frames), FRAME_STEP):
                    stream_until_fused(ros, client, frames[i], START_NS + i * 100_000_000, 90 if i == 0 else 20)
                mapped = client.get("/v1/robots/robot1/map").json()
        assert first.process.returncode == 0, first.output
        assert f"robot1: starting fresh for the ROS 2 robot robot1 (at {endpoint}) in {state}" in first.output
        assert "mapper bounds: [-10.0, -10.0, -1.0] .. [10.0, 10.0, 4.0] m, the mapper's default" in first.output
        assert f"reached the robot's Zenoh router at {endpoint}" in bridge_log.read_text()
        assert (state / "mapper-robot1" / "LATEST").is_file()  # the map was saved at shutdown

        with liftnav_up(up_args(endpoint, port, tmp_path, "again"), env=env) as again:
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=5) as client:
                stream_until_fused(ros, client, frames[0], START_NS + len(frames) * 100_000_000, 90)
                resumed = client.get("/v1/robots/robot1/map").json()
        assert again.process.returncode == 0, again.output
        said = next(line for line in again.output.splitlines() if line.startswith("robot1: resuming"))
        assert said.endswith(f"for the ROS 2 robot robot1 (at {endpoint}) from {state}"), said
        assert f"resumed the map of robot1 from {state}" in (tmp_path / "again" / "logs" / "mapper.log").read_text()
        # the first frame's view alone is a part of the room: the map served holds all the first run mapped
        assert resumed["map_version"] > mapped["map_version"], (mapped, resumed)
        assert resumed["origin"] == mapped["origin"] and resumed["shape"] == mapped["shape"], (mapped, resumed)
    finally:
        if robot is not None:
            robot.close()
