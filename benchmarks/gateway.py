"""`liftnav bench gateway`: "go to the tv" from REST request to reply on the whole local stack
(the demo world played and mapped first), and the dashboard's update delay.

Goal latency: wall time of `POST /v1/robots/robot1/goals {"query": "go to the tv"}` as a client
sees it, the map built and unchanged (a real user's request after the robot has looked around).
Update delay: poses published on the bus with the wall-clock time as their stamp; the time until
each arrives on the `/v1/events` stream a dashboard reads (same machine, same clock).
"""

import contextlib
import json
import threading
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from liftnav import keys
from liftnav.messages import RobotPose
from liftnav_tools.datasets import open_dataset
from liftnav_tools.gateway_client import follow_events, wait_until_lifted
from liftnav_tools.play import play
from liftnav_tools.sim.cache import rendered_world, world_service_env
from liftnav_tools.stack import LocalStack, free_tcp_ports

ROBOT = "robot1"
POSE_ROBOT = "probe"  # poses for the delay probe go to a robot of their own


def _pose_delay_ms(delays_ms: list):
    def on_event(_kind: str, data: dict) -> None:
        delays_ms.append((time.time_ns() - data["stamp_ns"]) / 1e6)

    return on_event


@contextlib.contextmanager
def mapped_demo_stack(log_dir: Path):
    """The whole stack with the demo world played, the tv lifted, the map settled and the
    planner's grid for it prepared."""
    port = free_tcp_ports(1)[0]
    with LocalStack(robot_id=ROBOT, http_port=port, log_dir=log_dir, service_env=world_service_env("demo")) as stack:
        play(stack.session, open_dataset(rendered_world("demo")), robot_id=ROBOT, rate_hz=10.0)
        with stack.client(timeout=30.0) as client:
            wait_until_lifted(client, "tv", timeout_s=30, robot_id=ROBOT)
            client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})  # the grid of this map
        yield stack



def add_arguments(parser) -> None:
    """`liftnav bench gateway`'s arguments."""
    parser.add_argument("--requests", type=int, default=50)
    parser.add_argument("--poses", type=int, default=40, help="poses sent for the update-delay probe")
    parser.add_argument("--log-dir", default="out/logs-bench-gateway")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    goal_ms, delays_ms, statuses = [], [], []
    with mapped_demo_stack(Path(args.log_dir)) as stack:
        with stack.client(timeout=30.0) as client:
            for _ in tqdm(range(args.requests), desc="goals", unit="request"):
                started = time.perf_counter()
                response = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})
                goal_ms.append((time.perf_counter() - started) * 1000)
                statuses.append(response.status_code)
        stop = threading.Event()
        reader = threading.Thread(
            target=follow_events,
            args=(stack.base_url, _pose_delay_ms(delays_ms), stop),
            kwargs={"robot_id": POSE_ROBOT, "token": stack.read_token},
            daemon=True,
        )
        reader.start()
        time.sleep(0.5)
        publisher = stack.session.declare_publisher(keys.pose(POSE_ROBOT))
        for _ in range(args.poses):
            pose = RobotPose(robot_id=POSE_ROBOT, stamp_ns=time.time_ns(), world_from_base=np.eye(4).tolist())
            publisher.put(pose.encode())
            time.sleep(0.25)  # under the stream's 5 Hz per-robot pose rate, so none is thinned out
        time.sleep(0.5)
        stop.set()
        publisher.undeclare()
    result = {
        "requests": len(goal_ms),
        "status_counts": {str(code): statuses.count(code) for code in sorted(set(statuses))},
        "goal_p50_ms": round(float(np.percentile(goal_ms, 50)), 1),
        "goal_p95_ms": round(float(np.percentile(goal_ms, 95)), 1),
        "update_delay_ms": round(float(np.median(delays_ms)), 2) if delays_ms else None,
        "update_delay_p95_ms": round(float(np.percentile(delays_ms, 95)), 2) if delays_ms else None,
        "poses_received": len(delays_ms),
        "poses_sent": args.poses,
    }
    print(f"gateway benchmark: demo world mapped, {len(goal_ms)} sequential goals, this machine")
    print(
        f"  'go to the tv' REST request to reply: p50 {result['goal_p50_ms']} ms, p95 {result['goal_p95_ms']} ms "
        f"(statuses {result['status_counts']})"
    )
    print(
        f"  dashboard update delay (bus pose -> /v1/events): median {result['update_delay_ms']} ms, "
        f"p95 {result['update_delay_p95_ms']} ms ({len(delays_ms)} of {args.poses} poses)"
    )
    if args.json:
        print(json.dumps(result))
    return result
