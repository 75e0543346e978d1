"""A dashboard's event stream shows a token only the robots it may see: a real gateway process,
poses of two robots on the bus, a stream per token. That robot1's pose did not reach the
robot2-only stream is read once that stream has shown the robot2 pose published after it."""

import json
import threading

import pytest

from liftnav import keys
from liftnav.messages import RobotPose
from liftnav_tools.gateway_client import follow_events
from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import running_stack, until

pytestmark = pytest.mark.integration
VIEWER, OTHER_FLEET = "viewer-token-0123456789", "robot2-only-token-0123456789"
GRANTS = [
    {"name": "viewer", "token": VIEWER, "scope": "read"},
    {"name": "robot2-operator", "token": OTHER_FLEET, "scope": "write", "robots": ["robot2"]},
]


def _pose(robot_id: str, x_m: float) -> bytes:  # pose events pass at most 5 Hz a robot: repeats are fine
    world_from_base = [[1, 0, 0, x_m], [0, 1, 0, 1.0], [0, 0, 1, 1.0], [0, 0, 0, 1]]
    return RobotPose(robot_id=robot_id, stamp_ns=1, world_from_base=world_from_base).encode()


def _published(stack, robot_id: str) -> bool:
    """Puts a pose of the robot (again: one put before the gateway's subscription reached this
    session would be lost); True."""
    stack.session.put(keys.pose(robot_id), _pose(robot_id, 1.0))
    return True


def test_the_event_stream_shows_a_token_only_its_robots(tmp_path):
    env = {"gateway": {"GATEWAY_TOKENS": json.dumps(GRANTS)}}
    with running_stack(tmp_path, ("gateway",), http_port=free_tcp_ports(1)[0], service_env=env) as stack:
        seen = {VIEWER: [], OTHER_FLEET: []}
        stop, connected = threading.Event(), threading.Semaphore(0)
        for token, events in seen.items():
            threading.Thread(
                target=follow_events,
                args=(stack.base_url, lambda kind, data, events=events: events.append((kind, data["robot_id"])), stop),
                kwargs={"token": token, "on_connected": connected.release},
                daemon=True,
            ).start()
        try:
            assert connected.acquire(timeout=10) and connected.acquire(timeout=10), "the event streams never connected"
            until(lambda: _published(stack, "robot1") and ("pose", "robot1") in seen[VIEWER], 10,
                  "the viewer seeing robot1's pose")  # fmt: skip
            until(lambda: _published(stack, "robot2") and ("pose", "robot2") in seen[OTHER_FLEET], 10,
                  "the robot2 stream seeing robot2's pose")  # fmt: skip
        finally:
            stop.set()
        assert set(seen[OTHER_FLEET]) == {("pose", "robot2")}  # robot1's came first, to the viewer only
        assert ("pose", "robot2") in seen[VIEWER]
