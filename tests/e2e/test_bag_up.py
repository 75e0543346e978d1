"""A rendered world exported as a rosbag2 MCAP (`liftnav world export demo OUT --format mcap`),
then played from the bare .mcap file by `liftnav up --dataset`: "go to the tv" succeeds, clear
of the world's GT mesh.

Its own stack: the source is the bag, which `liftnav up --dataset` plays from its start."""

import os
import subprocess
import sys
import time

import httpx
import numpy as np
import pytest

from liftnav.polyline import resample
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import liftnav_up, played_and_lifted, until

pytestmark = pytest.mark.e2e
TOKEN = "a-token-for-the-bag-test"


def test_up_plays_an_mcap_bag_to_the_tv(tmp_path):
    env = {**os.environ, "LIFTNAV_TOKEN": TOKEN}
    export = subprocess.run(
        [sys.executable, "-m", "liftnav_tools.cli", "world", "export", "demo", str(tmp_path / "demo"),
         "--format", "mcap"],
        capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip
    assert export.returncode == 0, export.stderr
    bag = tmp_path / "demo" / "demo.mcap"
    assert bag.is_file() and (tmp_path / "demo" / "metadata.yaml").is_file()
    port = free_tcp_ports(1)[0]
    args = ["--dataset", str(bag), "--port", str(port), "--log-dir", str(tmp_path / "logs"), "--state-dir", "",
            "--in-step"]  # fmt: skip
    with (
        liftnav_up(args, env=env) as up,
        httpx.Client(
            base_url=f"http://127.0.0.1:{port}", headers={"Authorization": f"Bearer {TOKEN}"}, timeout=30
        ) as client,
    ):
        until(played_and_lifted(client, {"tv"}), 150, "the bag played and the tv lifted", poll_s=0.5)
        time.sleep(1.0)
        response = client.post("/v1/robots/robot1/goals", json={"query": "go to the tv"})
        assert response.status_code == 201, response.text
        goal = response.json()
    assert goal["status"] == "handed_over" and goal["target"]["label"] == "tv", {
        k: goal.get(k) for k in ("reason", "message")
    }
    points = resample(np.asarray(goal["trajectory"]["points"]), 0.01)
    clearance_m = SurfaceDistance.from_ply(tmp_path / "demo" / "mesh.ply")(points)
    assert clearance_m.min() >= 0.1
    assert "reading demo.mcap" in up.output and up.process.returncode == 0, up.output[-2000:]
