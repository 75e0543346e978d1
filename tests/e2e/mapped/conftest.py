"""One mapped stack for the e2e tests of this folder, which only read it or add goals to it:
the whole stack on the demo world, its frames played in step with the mapper, the tv lifted;
the gateway with three grants and one CORS origin; the splatter (for photo views); every event a
viewer's stream got from before the first frame, recorded. It stops after the last test of this folder."""

import json
import threading
import time
from dataclasses import dataclass, field

import pytest

from liftnav_tools.datasets import open_dataset
from liftnav_tools.gateway_client import follow_events, wait_until_lifted
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.stack import SERVICES, LocalStack, free_tcp_ports
from tests.stack_fixture import running_stack, statuses, until

ROBOT = "robot1"
OPERATOR, VIEWER, OTHER_FLEET = "operator-token-0123456789", "viewer-token-0123456789", "robot2-only-token-0123456789"
GRANTS = [
    {"name": "operator", "token": OPERATOR, "scope": "write"},
    {"name": "viewer", "token": VIEWER, "scope": "read"},
    {"name": "robot2-operator", "token": OTHER_FLEET, "scope": "write", "robots": ["robot2"]},
]
ALLOWED_ORIGIN = "http://dashboard.example:3000"


@dataclass
class MappedStack:
    stack: LocalStack
    events: list[tuple[str, dict]] = field(default_factory=list)  # (kind, data), the viewer's, from the start
    played_at_s: float = 0.0  # wall clock when the stream had been played

    @property
    def base_url(self) -> str:
        return self.stack.base_url


def wait_for_the_splat(stack: LocalStack) -> None:
    """Until the splatter has taken in every keyframe of the stream (it works a share of the time
    while frames arrive, and catches up after)."""
    until(lambda: (s := statuses(stack.session).get("splatter")) and s["keyframes"] > 10
          and s["keyframes_waiting"] == 0, 120, "the splatter's keyframes")  # fmt: skip


@pytest.fixture(scope="package")
def mapped(tmp_path_factory, demo_dataset):
    env = world_service_env("demo")
    env["gateway"] = {"GATEWAY_TOKENS": json.dumps(GRANTS), "GATEWAY_CORS_ORIGINS": json.dumps([ALLOWED_ORIGIN])}
    tmp_path = tmp_path_factory.mktemp("mapped")
    port = free_tcp_ports(1)[0]
    # the splatter too, for the photo views: one step per keyframe and none while idle, one thread
    # (fewer keyframes, cheap steps, no share kept back for the mapper: the folder's tests wait for it)
    env["splatter"] = {"SPLATTER_ITERATIONS_PER_KEYFRAME": "1", "SPLATTER_REFINE_WHILE_IDLE": "false",
                       "SPLATTER_TORCH_THREADS": "1", "SPLATTER_DOWNSCALE": "4", "SPLATTER_KEYFRAME_ROTATION_DEG": "25",
                       "SPLATTER_KEYFRAME_TRANSLATION_M": "0.3", "SPLATTER_CPU_SHARE_WHILE_STREAMING": "1"}  # fmt: skip
    services = (*SERVICES, "splatter")
    with running_stack(tmp_path, services, robot_id=ROBOT, http_port=port, service_env=env, token=OPERATOR) as stack:
        mapped = MappedStack(stack)
        stop = threading.Event()
        recorder = threading.Thread(
            target=follow_events,
            args=(stack.base_url, lambda kind, data: mapped.events.append((kind, data)), stop),
            kwargs={"token": VIEWER},
            daemon=True,
        )
        recorder.start()
        play(stack.session, open_dataset(demo_dataset), robot_id=ROBOT, rate_hz=10.0, in_step_with_mapper=True,
             show_progress=False)  # fmt: skip
        mapped.played_at_s = time.time()
        with stack.client(timeout=30.0) as client:
            wait_until_lifted(client, "tv", timeout_s=30, robot_id=ROBOT)
        yield mapped
        stop.set()
