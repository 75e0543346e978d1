"""A user's mesh folder (y up, an OBJ, boxes in objects.json, no instance ids) through
`liftnav up --world DIR`: its generated camera path sees both rooms, and "go to the couch" from
the other room goes through the doorway, clear of the mesh the test wrote.

Its own stack: the world is the folder the test wrote."""

import os
import time

import httpx
import numpy as np
import pytest

from liftnav.polyline import resample
from liftnav.robot_description import RobotDescription
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.stack import free_tcp_ports
from tests.mesh_folder import DOOR_Y_M, flat_z_up, write_world_folder
from tests.stack_fixture import liftnav_up, played_and_lifted, until

pytestmark = pytest.mark.e2e
TOKEN = "world-folder-token"
ROBOT_RADIUS_M = RobotDescription().radius_m  # the stack runs with the default description


def test_up_runs_a_mesh_folder_to_a_gt_safe_goal(tmp_path):
    folder = tmp_path / "flat"
    write_world_folder(folder, up="y", suffix=".obj")
    port = free_tcp_ports(1)[0]
    args = ["--world", str(folder), "--port", str(port), "--log-dir", str(tmp_path / "logs"),
            "--state-dir", "", "--in-step"]  # fmt: skip
    headers = {"Authorization": f"Bearer {TOKEN}"}
    env = {**os.environ, "LIFTNAV_TOKEN": TOKEN, "LIFTNAV_CACHE": str(tmp_path / "cache")}
    with (
        liftnav_up(args, env=env),
        httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=30) as client,
    ):
        until(
            played_and_lifted(client, {"couch", "bed"}),
            150,
            "the world folder's frames played and both rooms' objects lifted",
            poll_s=0.5,
        )
        time.sleep(1.0)  # the last map slices
        start = np.asarray(client.get("/v1/robots/robot1").json()["position"])
        response = client.post("/v1/robots/robot1/goals", json={"query": "go to the couch"})
        assert response.status_code == 201, response.text
        goal = response.json()
    assert start[0] > 4.0, "the camera path should end in the second room"
    assert goal["status"] == "handed_over" and goal["target"]["label"] == "couch", {
        k: goal.get(k) for k in ("status", "reason", "detail", "target")
    }
    points = np.asarray(goal["trajectory"]["points"])
    mesh, _ = flat_z_up()  # the test's own geometry, not what LiftNav rendered
    dense = resample(points, 0.01)
    clearance_m = SurfaceDistance(np.asarray(mesh.vertices), np.asarray(mesh.triangles))(dense)
    assert clearance_m.min() >= ROBOT_RADIUS_M, f"the trajectory comes within {clearance_m.min():.3f} m of the mesh"
    crossing = dense[np.argmin(np.abs(dense[:, 0] - 4.0))]
    assert DOOR_Y_M[0] < crossing[1] < DOOR_Y_M[1]  # through the doorway
    assert points[-1][0] < 4.0
