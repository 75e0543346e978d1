"""A fleet in one stack, in the deployment's topology: `liftnav up --router` with two robots on
two worlds (a mapper and a lifter each, detector and planner shared); both are sent to different
objects at the same time and both trajectories keep clear of their own world's GT mesh.

Its own stack: two robots on two worlds in the router topology, which no other test has."""

import json
import threading
import time

import httpx
import numpy as np
import pytest

from liftnav.polyline import resample
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.cache import rendered_world
from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import liftnav_up

pytestmark = pytest.mark.e2e
TOKEN = "fleet-test-operator-token"
FLEET = {"robot1": ("demo", "go to the tv", "tv"), "robot2": ("bedroom", "go to the bed", "bed")}


def wait_for_labels(client: httpx.Client, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    missing = dict(FLEET)
    while missing and time.monotonic() < deadline:
        for robot, (_, _, label) in list(missing.items()):
            try:
                response = client.get(f"/v1/robots/{robot}/objects", params={"label": label})
                if response.status_code == 200 and response.json():
                    del missing[robot]
            except httpx.HTTPError:
                pass
        time.sleep(0.5)
    assert not missing, f"not lifted in time: {missing}"


def wait_for_settled_maps(client: httpx.Client, timeout_s: float, quiet_s: float = 2.0) -> None:
    """Until no robot's map version has changed for quiet_s: both mappers caught up with their streams
    (two worlds mapped at once on a small machine take a while)."""
    deadline = time.monotonic() + timeout_s
    last, changed = None, time.monotonic()
    while time.monotonic() < deadline:
        versions = {r["robot_id"]: r["map_version"] for r in client.get("/v1/robots").json()}
        if versions != last:
            last, changed = versions, time.monotonic()
        elif time.monotonic() - changed >= quiet_s:
            return
        time.sleep(0.25)
    raise AssertionError(f"the maps kept changing for {timeout_s:.0f} s: {last}")


def test_two_robots_reach_two_objects_at_once(tmp_path):
    port = free_tcp_ports(1)[0]
    # --in-step: each stream waits for its own mapper, so a machine loaded by other tests maps the
    # same worlds (at 10 Hz the mappers coalesced frames under load, and once the planner rightly
    # refused a trajectory 0.089 m from a surface in the thinner map)
    args = ["--router", "--port", str(port), "--log-dir", str(tmp_path / "logs"), "--state-dir", "",
            "--token", TOKEN, "--in-step"]  # fmt: skip
    for robot, (world, _, _) in FLEET.items():
        args += ["--world", world, "--robot", robot]
    goals = {}
    with liftnav_up(args) as up:
        headers = {"Authorization": f"Bearer {TOKEN}"}
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=30.0) as client:
            wait_for_labels(client, timeout_s=120)
            wait_for_settled_maps(client, timeout_s=60)
            robots = {r["robot_id"]: r for r in client.get("/v1/robots").json()}
            assert set(robots) == set(FLEET)
            for robot in FLEET:
                assert {"mapper", "lifter", "planner", "detector", "gateway"} <= set(robots[robot]["services_alive"])
            mappers = [s for s in client.get("/v1/services").json() if s["name"] == "mapper"]
            assert sorted(s["robot_id"] for s in mappers) == sorted(FLEET)

            def send(robot: str) -> None:
                goals[robot] = client.post(f"/v1/robots/{robot}/goals", json={"query": FLEET[robot][1]})

            senders = [threading.Thread(target=send, args=(robot,)) for robot in FLEET]
            for sender in senders:
                sender.start()
            for sender in senders:
                sender.join()
    assert up.process.returncode == 0, up.output
    for robot, (world, _, label) in FLEET.items():
        assert goals[robot].status_code == 201, goals[robot].text
        goal = goals[robot].json()
        assert goal["status"] == "handed_over", f"{robot}: {goal['reason']}: {goal['message']}"
        assert goal["target"]["label"] == label
        dataset_dir = rendered_world(world)
        points = np.array(goal["trajectory"]["points"])
        clearance_m = SurfaceDistance.from_ply(dataset_dir / "mesh.ply")(resample(points, 0.01))
        assert clearance_m.min() >= 0.1, f"{robot}: {clearance_m.min():.3f} m from {world}'s surfaces"
        truth = next(o for o in json.loads((dataset_dir / "objects.json").read_text()) if o["label"] == label)
        gap = np.maximum(np.maximum(np.array(truth["aabb_min"]) - points[-1], points[-1] - truth["aabb_max"]), 0)
        assert np.linalg.norm(gap) < 0.6, f"{robot} stops {np.linalg.norm(gap):.2f} m from the {label}"
