"""`liftnav up` as a user runs it: serves the gateway to the token it was given (LIFTNAV_TOKEN),
prints a read-only dashboard link, and Ctrl-C stops every child, no orphans.

Its own stack: what is tested is how `liftnav up` starts and stops."""

import os
import time
from pathlib import Path

import httpx
import pytest

from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import liftnav_up

pytestmark = pytest.mark.e2e


def children_of(pid: int) -> list[int]:
    children = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            children.append(int(stat.parent.name))
    return children


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"


TOKEN = "a-token-of-the-operators-own-choosing"


def test_up_serves_the_world_and_stops_cleanly(tmp_path):
    port = free_tcp_ports(1)[0]
    args = ["--world", "demo", "--port", str(port), "--log-dir", str(tmp_path / "logs"),
            "--state-dir", str(tmp_path / "state"), "--in-step"]  # fmt: skip
    # A service of the test tree's, named in LIFTNAV_EXTRA_SERVICES: `liftnav up` runs it with the rest.
    env = {**os.environ, "LIFTNAV_TOKEN": TOKEN, "LIFTNAV_EXTRA_SERVICES": "tests.extra_service:SPEC"}
    with liftnav_up(args, env=env) as up:
        deadline = time.monotonic() + 90
        objects = []
        while time.monotonic() < deadline and not objects:
            try:
                response = httpx.get(
                    f"http://127.0.0.1:{port}/v1/robots/robot1/objects",
                    headers={"Authorization": f"Bearer {TOKEN}"},
                    timeout=2,
                )
                objects = response.json() if response.status_code == 200 else []
            except httpx.HTTPError:
                pass
            time.sleep(0.5)
        assert objects, "liftnav up never served a registry"
        anonymous = httpx.post(f"http://127.0.0.1:{port}/v1/robots/robot1/goals", json={"query": "go to the tv"})
        assert anonymous.status_code == 401
        services = children_of(up.process.pid)
        assert len(services) == 7  # LiftNav's six and the echo service
        listed = httpx.get(
            f"http://127.0.0.1:{port}/v1/services", headers={"Authorization": f"Bearer {TOKEN}"}, timeout=5
        ).json()
        assert any(s["name"] == "echo" and s["alive"] for s in listed), listed
    output = up.output
    assert up.process.returncode == 0, output
    assert "LiftNav stopped" in output
    assert f"write token (goals):  {TOKEN}" in output
    read_link = next(line for line in output.splitlines() if "dashboard, read-only" in line)
    assert "?token=" in read_link and TOKEN not in read_link
    assert not [pid for pid in services if alive(pid)]
    assert (tmp_path / "state" / "mapper-robot1" / "LATEST").is_file()  # the map was saved at shutdown
