"""Every subscriber of every service is sent malformed, wrong-schema, wrong-version and truncated
messages: each is logged, counted (the services' status queries say so, key by key) and dropped,
and the stack serves "go to the tv" from correct messages afterwards."""

import numpy as np
import pytest

from liftnav import keys, wire
from liftnav.messages import Detections, ObjectList, RobotPose
from liftnav_tools.datasets import open_dataset
from liftnav_tools.gateway_client import wait_until_lifted
from liftnav_tools.play import frame_message, play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.stack import SERVICES, free_tcp_ports
from tests.conftest import object_instance
from tests.integration.test_planner_process import full_map
from tests.stack_fixture import running_stack, statuses, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def bad_payloads(good, other) -> list[bytes]:
    """Malformed, another schema, another version of the same schema, truncated."""
    name, _, version = good.SCHEMA.rpartition("/")
    return [
        b"\x00not a liftnav message",
        other.encode(),
        wire.pack(f"{name}/{int(version) + 7}", good.model_dump(mode="python")),
        good.encode()[:-7],
    ]


def test_every_subscriber_drops_and_counts_bad_messages_and_keeps_serving(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    pose = RobotPose(robot_id=ROBOT, stamp_ns=1, world_from_base=np.eye(4).tolist())
    goods = {
        keys.rgbd(ROBOT): frame_message(dataset[0], ROBOT, 1),
        keys.detections(ROBOT): Detections(
            robot_id=ROBOT, frame_id=0, stamp_ns=1, width_px=320, height_px=240, backend="sim", detections=[]
        ),
        keys.map_slices(ROBOT): full_map(ROBOT),
        keys.objects(ROBOT): ObjectList(robot_id=ROBOT, version=1, objects=[object_instance()]),
        keys.pose(ROBOT): pose,
    }
    subscribers = {  # key -> the services subscribed to it
        keys.rgbd(ROBOT): ("mapper", "detector"),
        keys.detections(ROBOT): ("lifter",),
        keys.fused_depth(ROBOT): ("lifter",),
        keys.map_slices(ROBOT): ("planner", "navigator", "gateway"),
        keys.objects(ROBOT): ("planner", "navigator", "gateway"),
        keys.pose(ROBOT): ("navigator", "gateway"),
    }
    port = free_tcp_ports(1)[0]
    with running_stack(
        tmp_path, SERVICES, robot_id=ROBOT, http_port=port, service_env=world_service_env("demo")
    ) as stack:
        for key in subscribers:
            good = goods.get(key, goods[keys.detections(ROBOT)])  # fused depth: any message of another schema
            other = pose if key != keys.pose(ROBOT) else goods[keys.objects(ROBOT)]
            payloads = bad_payloads(good, other)
            if key == keys.fused_depth(ROBOT):
                payloads[2] = wire.pack("liftnav.FusedDepth/8", {})  # a future version
            for payload in payloads:
                stack.session.put(key, payload)

        def all_counted():
            counted = statuses(stack.session)
            every = all(counted[s]["dropped"].get(k, 0) >= 4 for k, services in subscribers.items() for s in services)
            return every and counted

        counted = until(all_counted, 15, "every subscriber counting the 4 bad messages")
        stack.check_alive()
        for key, services in subscribers.items():
            for service in services:
                dropped = counted[service]["dropped"].get(key, 0)
                assert dropped == 4, f"{service} counted {dropped} of the 4 bad messages on {key}"

        # Correct messages afterwards: the whole pipeline still works.
        frames = [dataset[i] for i in range(0, len(dataset), 3)]
        play(stack.session, frames, robot_id=ROBOT, rate_hz=8.0, in_step_with_mapper=True, show_progress=False)
        with stack.client(timeout=30.0) as client:
            wait_until_lifted(client, "tv", timeout_s=30, robot_id=ROBOT)
            goal = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})
            assert goal.status_code == 201 and goal.json()["status"] == "handed_over", goal.text
        stack.check_alive()
