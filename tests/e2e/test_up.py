"""`liftnav up` as a user runs it: serves the gateway to the token it was given (LIFTNAV_TOKEN),
prints a read-only dashboard link, and Ctrl-C stops every child, no orphans; then, with the same
state folder, the kitchen, and the demo again: each world is served its own objects only, the
demo's map and objects are resumed the second time, and a line says so each time.

Its own stacks: what is tested is how `liftnav up` starts, stops and starts again."""

import json
import os
import time
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest

from liftnav_tools.sim.worlds import build_world
from liftnav_tools.stack import free_tcp_ports
from liftnav_tools.state_layout import world_key
from tests.stack_fixture import liftnav_up, until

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


def up_args(world: str, port: int, tmp_path: Path, run: str) -> list[str]:
    return ["--world", world, "--port", str(port), "--log-dir", str(tmp_path / run / "logs"),
            "--state-dir", str(tmp_path / "state"), "--in-step", "--rate-hz", "20"]  # fmt: skip


def served_objects(port: int, within_s: float) -> list[dict]:
    """The first non-empty registry the gateway serves for robot1."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        try:
            response = httpx.get(f"http://127.0.0.1:{port}/v1/robots/robot1/objects",
                                 headers={"Authorization": f"Bearer {TOKEN}"}, timeout=2)  # fmt: skip
            if response.status_code == 200 and response.json():
                return response.json()
        except httpx.HTTPError:
            pass
        time.sleep(0.5)
    raise AssertionError(f"liftnav up served no registry within {within_s:.0f} s")


def test_up_serves_the_world_stops_cleanly_and_keeps_each_worlds_state_apart(tmp_path):
    port = free_tcp_ports(1)[0]
    args = up_args("demo", port, tmp_path, "first")
    # A service of the test tree's, named in LIFTNAV_EXTRA_SERVICES: `liftnav up` runs it with the rest.
    env = {**os.environ, "LIFTNAV_TOKEN": TOKEN, "LIFTNAV_EXTRA_SERVICES": "tests.extra_service:SPEC"}
    with liftnav_up(args, env=env) as up:
        served_objects(port, 90)
        anonymous = httpx.post(f"http://127.0.0.1:{port}/v1/robots/robot1/goals", json={"query": "go to the tv"})
        assert anonymous.status_code == 401
        services = children_of(up.process.pid)
        assert len(services) == 7  # LiftNav's six and the echo service
        listed = httpx.get(
            f"http://127.0.0.1:{port}/v1/services", headers={"Authorization": f"Bearer {TOKEN}"}, timeout=5
        ).json()
        assert any(s["name"] == "echo" and s["alive"] for s in listed), listed
        demo_objects = served_objects(port, 5)
    output = up.output
    assert up.process.returncode == 0, output
    assert "LiftNav stopped" in output
    assert f"write token (goals):  {TOKEN}" in output
    read_link = next(line for line in output.splitlines() if "dashboard, read-only" in line)
    assert "?token=" in read_link and TOKEN not in read_link
    assert not [pid for pid in services if alive(pid)]
    assert "robot1: starting fresh for the world demo in" in output
    demo_state = next((tmp_path / "state" / "robot1").glob("world-demo-*"))
    assert (demo_state / "mapper-robot1" / "LATEST").is_file()  # the map was saved at shutdown

    # The kitchen with the same state folder: a fresh map and registry, none of the demo's objects.
    with liftnav_up(up_args("kitchen", port, tmp_path, "kitchen"), env=env) as kitchen:
        kitchen_objects = served_objects(port, 90)
    assert kitchen.process.returncode == 0, kitchen.output
    assert "robot1: starting fresh for the world kitchen in" in kitchen.output
    for o in kitchen_objects:
        assert not any(d["label"] == o["label"] and np.allclose(d["centroid"], o["centroid"], atol=0.01)
                       for d in demo_objects), f"the kitchen was served the demo's {o['label']}"  # fmt: skip
    assert next((tmp_path / "state" / "robot1").glob("world-kitchen-*")) != demo_state

    # The demo again: its own map and objects, resumed, and said so.
    with liftnav_up(up_args("demo", port, tmp_path, "again"), env=env) as again:
        resumed_objects = served_objects(port, 60)
    assert again.process.returncode == 0, again.output
    said = next(line for line in again.output.splitlines() if line.startswith("robot1: "))
    assert said.startswith("robot1: resuming its map (saved "), said
    assert said.endswith(f"for the world demo from {demo_state}"), said
    held = {o["id"]: o["label"] for o in resumed_objects}
    assert {o["id"]: o["label"] for o in demo_objects}.items() <= held.items()
    mapper_log = (tmp_path / "again" / "logs" / "mapper.log").read_text()
    assert f"resumed the map of robot1 from {demo_state}" in mapper_log


def test_a_service_that_cannot_start_and_a_snapshot_that_no_longer_fits_are_a_sentence_each(tmp_path):
    """A bad model path: the detector stays down, the rest serve. A map snapshot of another voxel
    size where the demo's state is: set aside, named on the terminal, the map starts empty."""
    from services.mapper.mapping import Mapper
    from services.mapper.snapshot import save_snapshot
    from services.mapper.tsdf import TsdfParams

    port = free_tcp_ports(1)[0]
    env = {**os.environ, "LIFTNAV_TOKEN": TOKEN, "DETECTOR_BACKEND": "yolo", "DETECTOR_MODEL_PATH": "/no/such.onnx"}
    headers = {"Authorization": f"Bearer {TOKEN}"}
    demo_state = tmp_path / "state" / "robot1" / world_key(build_world("demo"))
    other = Mapper(TsdfParams(block_count=2000, voxel_size_m=0.04), planning_cell_m=0.2,
                   bounds_min_m=(-2, -2, -0.4), bounds_max_m=(2, 2, 3))  # fmt: skip
    unfit = save_snapshot(demo_state / "mapper-robot1", other, map_version=7)
    with liftnav_up(["--world", "demo", "--port", str(port), "--log-dir", str(tmp_path / "logs"),
                     "--state-dir", str(tmp_path / "state"), "--in-step"], env=env) as up:  # fmt: skip
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=5) as client:
            until(lambda: _get(client, "/v1/robots/robot1/map").status_code == 200, 90, "the map served")
            rows = {row["name"]: row for row in client.get("/v1/services").json()}
            view = client.get("/v1/robots/robot1/view.png")  # no splatter runs: the TSDF's colour, and it says so
        show_the_operator_a_service_down(port)
    assert up.process.returncode == 0, up.output
    said = [line for line in up.output.splitlines() if "could not start" in line]
    assert said == [
        "liftnav: detector could not start: invalid settings (environment variables DETECTOR_*): the yolo backend "
        f"needs DETECTOR_MODEL_PATH to name an ONNX file (got /no/such.onnx) (its log: {tmp_path / 'logs'}/"
        "detector.log); the rest serve without it"
    ], up.output
    assert "Traceback" not in up.output
    aside = [line for line in up.output.splitlines() if "moved it aside to" in line]
    assert len(aside) == 1 and aside[0].startswith(f"liftnav: mapper: the map snapshot {unfit} was made with other map")
    (kept,) = unfit.parent.glob(f"{unfit.name}.other-settings-*")  # whole: the next snapshot may take its name
    assert json.loads((kept / "meta.json").read_text())["map_version"] == 7
    assert view.status_code == 200 and view.headers["X-View-Source"] == "tsdf", view.text
    assert "no splatter runs for robot1" in view.headers["X-View-Note"]
    shown = cv2.imdecode(np.frombuffer(view.content, np.uint8), cv2.IMREAD_COLOR).sum(axis=2) > 30
    assert shown.mean() > 0.5  # from where the camera is, the map it fused there
    assert rows["detector"]["state"] == "failed" and not rows["detector"]["alive"] and rows["detector"]["restarts"] == 0
    assert all(rows[name]["alive"] for name in ("mapper", "lifter", "planner", "navigator", "gateway")), rows


def _get(client: httpx.Client, path: str) -> httpx.Response:
    try:
        return client.get(path)
    except httpx.HTTPError:
        return httpx.Response(503)  # not serving yet


def show_the_operator_a_service_down(port: int) -> None:
    """The dashboard in Chromium with the detector down: its row says failed; out/dashboard-service-down.png."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    from tests.browser import chromium_driver

    driver = chromium_driver()
    try:
        driver.get(f"http://127.0.0.1:{port}/?token={TOKEN}")
        failed = '#services tr[data-service="detector"][data-alive="false"]'
        WebDriverWait(driver, 30).until(lambda d: d.find_elements(By.CSS_SELECTOR, failed))
        assert "failed" in driver.find_element(By.CSS_SELECTOR, failed).text
        Path("out").mkdir(exist_ok=True)
        assert driver.save_screenshot("out/dashboard-service-down.png")
    finally:
        driver.quit()
