"""`liftnav up --world demo --sim-robot`: a simulated robot looks around, its map and registry
grow from what its own camera sees, and after "go to the tv" it flies the planned trajectory to
its end (issue 19: the robot goes there; the goal's statuses past `succeeded` are still to come)."""

import json
import os

import httpx
import numpy as np
import pytest

from liftnav.gateway_client import wait_until_lifted
from liftnav.stack import free_tcp_ports
from tests.stack_fixture import liftnav_up, until

pytestmark = pytest.mark.e2e
TOKEN = "sim-robot-test-token"


def test_a_simulated_robot_maps_what_it_sees_and_flies_to_the_tv(tmp_path):
    port = free_tcp_ports(1)[0]
    args = ["--world", "demo", "--sim-robot", "--port", str(port), "--log-dir", str(tmp_path / "logs"),
            "--state-dir", ""]  # fmt: skip
    with liftnav_up(args, env={**os.environ, "LIFTNAV_TOKEN": TOKEN}) as up:
        with httpx.Client(
            base_url=f"http://127.0.0.1:{port}", headers={"Authorization": f"Bearer {TOKEN}"}, timeout=30
        ) as client:

            def robot():
                try:
                    response = client.get("/v1/robots/robot1")
                except httpx.HTTPError:
                    return None
                return response.json() if response.status_code == 200 else None

            start = np.array(until(robot, 120, "the simulated robot's pose at the gateway")["position"])
            wait_until_lifted(client, "tv", timeout_s=120, robot_id="robot1")  # seen while it looks around
            goal = client.post("/v1/robots/robot1/goals", json={"query": "go to the tv"})
            assert goal.status_code == 201 and goal.json()["status"] == "succeeded", goal.text
            end = np.array(goal.json()["trajectory"]["points"][-1])
            duration_s = goal.json()["trajectory"]["times_s"][-1]
            assert np.linalg.norm(end - start) > 0.5  # a flight, not a turn in place

            def arrived():
                position = robot()["position"]
                return position if np.linalg.norm(np.array(position) - end) < 0.05 else None

            until(arrived, duration_s + 30, "the robot at the trajectory's end", poll_s=0.2)
    assert up.process.returncode == 0, up.output[-3000:]
    line = next(line for line in up.output.splitlines() if line.startswith("simulated robot robot1: "))
    monitor = json.loads(line.split(": ", 1)[1])
    assert monitor["trajectories_received"] == 1 and monitor["gt_collisions"] == 0
    assert monitor["gt_closest_approach_m"] >= 0.1  # the robot radius, from the world's own mesh
