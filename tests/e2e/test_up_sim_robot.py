"""`liftnav up --world demo --sim-robot`: a simulated robot looks around, its map and registry
grow from what its own camera sees; after "go to the tv" it flies the planned trajectory to its
end, the goal executing (distance and time left) then arrived; a goal sent while another is flown
replaces it; a goal canceled in flight stops the robot short of it, at rest.

Its own stacks: the robot's flights and cancels move it, and the second test needs it at rest after
its look-around."""

import json
import os
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from liftnav_tools.gateway_client import wait_until_lifted
from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import liftnav_up, until

pytestmark = [pytest.mark.e2e, pytest.mark.flies]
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
            # the look-around over (it rose 0.3 m), its body's volume in the map the planner has
            risen = until(lambda: (r := robot())["position"][2] > start[2] + 0.29 and r, 60, "the rise done",
                          poll_s=0.2)  # fmt: skip
            # a map fused from a frame after the rise: the mapper has cleared the body where it rests
            until(lambda: (robot()["map_frames_through_stamp_ns"] or 0) >= risen["pose_stamp_ns"], 60,
                  "the map after the rise")  # fmt: skip
            start = np.array(robot()["position"])
            goal = client.post("/v1/robots/robot1/goals", json={"query": "go to the tv"})
            assert goal.status_code == 201 and goal.json()["status"] == "handed_over", goal.text
            end = np.array(goal.json()["trajectory"]["points"][-1])
            duration_s = goal.json()["trajectory"]["times_s"][-1]
            assert np.linalg.norm(end - start) > 0.5  # a flight, not a turn in place

            goal_id = goal.json()["goal_id"]
            seen = []

            def status_is(wanted):
                record = client.get(f"/v1/robots/robot1/goals/{goal_id}").json()
                seen.append(record)
                return record if record["status"] == wanted else None

            arrived = until(lambda: status_is("arrived"), duration_s + 30, "the goal arrived", poll_s=0.2)
            executing = [r for r in seen if r["status"] == "executing"]
            assert executing and max(r["distance_remaining_m"] for r in executing) > 0.3, seen[:3]
            assert arrived["distance_remaining_m"] < 0.15
            assert np.linalg.norm(np.array(robot()["position"]) - end) < 0.15  # the arrival tolerance

            # a goal sent while one is flown replaces it: the robot brakes, the new one flies from there
            back = client.post("/v1/robots/robot1/goals", json={"position": start.tolist()})
            goal_id = back.json()["goal_id"]
            until(lambda: status_is("executing"), 10, "the goal back executing", poll_s=0.1)
            again = client.post("/v1/robots/robot1/goals", json={"query": "go to the tv"})
            assert again.status_code == 201 and again.json()["status"] == "handed_over", again.text
            replaced = client.get(f"/v1/robots/robot1/goals/{goal_id}").json()
            goal_id = again.json()["goal_id"]
            assert replaced["status"] == "canceled" and replaced["message"] == f"replaced by goal {goal_id}"
            until(lambda: status_is("arrived"), 30, "the replacing goal arrived", poll_s=0.2)

            # back towards the start, canceled in flight: the robot brakes and rests short of it
            back = client.post("/v1/robots/robot1/goals", json={"position": start.tolist()})
            assert back.status_code == 201 and back.json()["status"] == "handed_over", back.text
            goal_id = back.json()["goal_id"]
            until(lambda: status_is("executing"), 10, "the second goal executing", poll_s=0.1)
            canceled = client.post(f"/v1/robots/robot1/goals/{goal_id}/cancel")
            assert canceled.status_code == 200 and canceled.json()["status"] == "canceled"
            time.sleep(2.0)  # braking from at most 1 m/s at 1 m/s² takes 1 s
            first = np.array(robot()["position"])
            time.sleep(1.0)
            assert np.linalg.norm(np.array(robot()["position"]) - first) < 1e-3  # at rest
            assert np.linalg.norm(first - start) > 0.2  # short of the canceled goal
            assert client.post(f"/v1/robots/robot1/goals/{goal_id}/cancel").status_code == 409
    assert up.process.returncode == 0, up.output[-3000:]
    line = next(line for line in up.output.splitlines() if line.startswith("simulated robot robot1: "))
    monitor = json.loads(line.split(": ", 1)[1])
    # four goals flown; a newer map version that brings an obstacle nearer than the radius to the
    # trajectory ahead replans one (seen: 0.09 m from the unknown space at z 1.66 beside the risen
    # robot, which its second turn was still clearing)
    assert monitor["trajectories_received"] >= 4 and monitor["gt_collisions"] == 0, monitor
    assert monitor["gt_closest_approach_m"] >= 0.1  # the robot radius, from the world's own mesh


def test_the_dashboard_shows_the_robot_flying_to_a_goal_typed_by_a_user(tmp_path):
    """In a real headless Chromium: "go to the tv" typed on the dashboard of `liftnav up --sim-robot`;
    the pose marker moves and the status line follows the goal to `arrived`."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    from tests.browser import chromium_driver

    port = free_tcp_ports(1)[0]
    args = ["--world", "demo", "--sim-robot", "--port", str(port), "--log-dir", str(tmp_path / "logs"),
            "--state-dir", ""]  # fmt: skip
    with liftnav_up(args, env={**os.environ, "LIFTNAV_TOKEN": TOKEN}):
        with httpx.Client(
            base_url=f"http://127.0.0.1:{port}", headers={"Authorization": f"Bearer {TOKEN}"}, timeout=30
        ) as client:
            until(lambda: _ok(client, "/v1/robots/robot1"), 120, "the simulated robot's pose at the gateway")
            wait_until_lifted(client, "tv", timeout_s=120, robot_id="robot1")
            risen = until(lambda: (r := client.get("/v1/robots/robot1").json())["position"][2] > 1.69 and r, 60,
                          "the look-around's rise")  # fmt: skip
            # a map fused from a frame after the rise: the mapper has cleared the body where it rests
            through = lambda: client.get("/v1/robots/robot1").json()["map_frames_through_stamp_ns"] or 0  # noqa: E731
            until(lambda: through() >= risen["pose_stamp_ns"], 60, "the map after the rise")
        driver = chromium_driver()
        try:
            driver.get(f"http://127.0.0.1:{port}/?token={TOKEN}")
            wait = WebDriverWait(driver, 30)
            wait.until(lambda d: d.find_element(By.ID, "map").get_attribute("data-pose"))
            before = [float(v) for v in driver.find_element(By.ID, "map").get_attribute("data-pose").split(",")]
            field = driver.find_element(By.CSS_SELECTOR, "#goal-form input")
            field.clear()
            field.send_keys("go to the tv")
            driver.find_element(By.CSS_SELECTOR, "#goal-form button").click()
            WebDriverWait(driver, 120).until(
                lambda d: (
                    d.find_element(By.ID, "status").get_attribute("data-goal-status")
                    in ("arrived", "failed", "canceled")
                )
            )
            status = driver.find_element(By.ID, "status")
            assert status.get_attribute("data-goal-status") == "arrived", status.text
            after = [float(v) for v in driver.find_element(By.ID, "map").get_attribute("data-pose").split(",")]
            assert np.linalg.norm(np.subtract(after, before)) > 0.5, (before, after)
            assert "arrived" in driver.find_element(By.ID, "status").text
            assert int(driver.find_element(By.ID, "map").get_attribute("data-flown")) > 3  # the path flown, drawn
            Path("out").mkdir(exist_ok=True)
            driver.save_screenshot("out/dashboard-sim-robot.png")
        finally:
            driver.quit()


def _ok(client: httpx.Client, path: str) -> bool:
    try:
        return client.get(path).status_code == 200
    except httpx.HTTPError:
        return False
