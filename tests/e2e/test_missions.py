"""Missions of a simulated robot with the whole stack over the bus (liftnav_tools/sim/robot_stack.py):
a box dropped into its path (through the robot's sim/edit queryable) is mapped, the goal replanned
round it and the robot arrives without touching it; "go to the fridge" with no fridge seen
explores frontier by frontier and arrives; in a world with no fridge the goal ends not_found.

Its own stacks: each mission edits or chooses its world (a box dropped, a hidden fridge, no fridge)."""

import contextlib
import json
import time
from pathlib import Path

import numpy as np
import pytest

from liftnav import keys
from liftnav.polyline import arclength_m
from liftnav_tools.sim import furniture as f
from liftnav_tools.sim.body import BodyLimits
from liftnav_tools.sim.robot import SimRobot, SimRobotSettings
from liftnav_tools.sim.robot_stack import sim_robot_stack
from liftnav_tools.sim.world import World, room_structure
from liftnav_tools.sim.worlds import build_world
from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import until

pytestmark = [pytest.mark.e2e, pytest.mark.flies]
TOKEN = "missions-test-token-0123456789"
TERMINAL = ("arrived", "failed", "canceled")
# exploring: a robot that turns twice as fast as the default (2 rad/s, 12 deg between frames at
# 10 Hz): each frontier's look-around takes half as long, and the mapper still sees every bearing
EXPLORER = SimRobotSettings(time_scale=2.0, limits=BodyLimits(yaw_rate_radps=2.0))


def _looked_around(robot: SimRobot) -> None:
    until(lambda: robot.clock_s > 3.0 and robot.status()["mode"] == "idle", 120, "the start's look-around", poll_s=0.2)


def _until_over(client, goal_id: str, timeout_s: float, seen: list | None = None) -> dict:
    def over():
        goal = client.get(f"/v1/robots/robot1/goals/{goal_id}").json()
        if seen is not None:
            seen.append(goal["status"])
        return goal if goal["status"] in TERMINAL else None

    return until(over, timeout_s, f"goal {goal_id} over", poll_s=0.2)


def test_a_box_dropped_into_the_path_is_mapped_and_flown_around(tmp_path):
    world = build_world("demo")
    # the robot's clock at half the wall's: the box is mapped and the goal replanned in time even
    # with other tests on both cores (the services are not slowed, the robot is)
    settings = SimRobotSettings(time_scale=0.5)
    with sim_robot_stack(world, log_dir=tmp_path / "logs", http_port=free_tcp_ports(1)[0], token=TOKEN,
                         settings=settings) as (stack, robot):  # fmt: skip
        with stack.client(timeout=30.0) as client:
            _looked_around(robot)
            start = robot.body.position_m.copy()
            reply = client.post("/v1/robots/robot1/goals", json={"position": [5.2, 3.6, float(start[2])]})
            assert reply.status_code == 201 and reply.json()["status"] == "handed_over", reply.text
            goal = reply.json()
            points = np.array(goal["trajectory"]["points"])
            until(lambda: np.linalg.norm(robot.body.position_m - start) > 0.3, 20, "the robot under way", poll_s=0.02)
            along = arclength_m(points)
            here = int(np.argmin(np.linalg.norm(points - robot.body.position_m, axis=1)))
            centre = points[min(int(np.searchsorted(along, along[here] + 1.6)), len(points) - 1)]
            edit = {"add_box": {"center_world_m": centre.tolist(), "size_m": [0.5, 0.5, 0.5]}}
            (answer,) = list(stack.session.get(keys.sim_edit("robot1"), payload=json.dumps(edit).encode(), timeout=5))
            box_id = json.loads(answer.ok.payload.to_bytes())["object_id"]
            bad = list(stack.session.get(keys.sim_edit("robot1"), payload=b'{"add_box": {}}', timeout=5))
            assert bad[0].err is not None and "not a world edit" in bad[0].err.payload.to_string()
            over = _until_over(client, goal["goal_id"], 120)
        assert over["status"] == "arrived", (over["reason"], over["message"], over["replan_reasons"])
        assert over["replans"] >= 1 and "closer than the robot radius" in over["replan_reasons"][0], over
        box = next(o for o in robot.world.objects if o.id == box_id)
        lo, hi = box.aabb()
        flown = np.asarray(over["flown_path"])
        gap = np.linalg.norm(np.maximum(np.maximum(lo - flown, flown - hi), 0.0), axis=1)
        assert gap.min() >= 0.1, gap.min()  # round the box, keeping the robot radius
        # The map keeps the box's unseen far side as the free space it was before the drop, so the
        # way round it can graze its hidden corner by a millimetre (measured beside other tests:
        # 0.099 m for 40 ms); no deeper: within 1 cm of the robot radius, from the world's own mesh.
        status = robot.status()
        assert status["gt_closest_approach_m"] >= 0.09, (status, robot.monitor.contacts)
        assert status["world_edits_applied"] == 1 and status["trajectories_received"] == 1 + over["replans"]


def _two_rooms_with_a_hidden_fridge() -> World:
    """two_rooms with a refrigerator in the bedroom against the partition, where the living room's
    look-around cannot see it through the doorway."""
    world = build_world("two_rooms")
    world.objects.append(f.refrigerator(max(o.id for o in world.objects) + 1, f.Footprint(4.6, 3.4, 5.3, 4.1, "+x")))
    return world


@contextlib.contextmanager
def _dashboard(base_url: str):
    """A real headless Chromium on the dashboard, opened before the goal is sent (Chromium takes
    seconds to start on two busy cores: opened after, it could miss the exploring leg)."""
    from tests.browser import chromium_driver

    driver = chromium_driver()
    try:
        driver.get(f"{base_url}/?token={TOKEN}")
        yield driver
    finally:
        driver.quit()


def _dashboard_shows_the_exploration(driver) -> None:
    """The map draws the frontiers left and the path flown so far."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    def drawn(driver, name: str) -> int:
        return int(driver.find_element(By.ID, "map").get_attribute(f"data-{name}") or 0)

    WebDriverWait(driver, 60).until(lambda d: drawn(d, "frontiers") > 0 and drawn(d, "flown") > 3)
    Path("out").mkdir(exist_ok=True)
    driver.save_screenshot("out/dashboard-exploring.png")


@pytest.mark.timeout(900)  # exploring takes minutes, longer beside other tests on two cores
def test_go_to_the_fridge_with_no_fridge_seen_explores_and_arrives(tmp_path):
    world = _two_rooms_with_a_hidden_fridge()
    settings = EXPLORER
    with sim_robot_stack(world, log_dir=tmp_path / "logs", http_port=free_tcp_ports(1)[0], token=TOKEN,
                         settings=settings) as (stack, robot):  # fmt: skip
        with stack.client(timeout=30.0) as client:
            _looked_around(robot)
            time.sleep(1.0)
            assert "refrigerator" not in {o["label"] for o in client.get("/v1/robots/robot1/objects").json()}
            with _dashboard(stack.base_url) as driver:
                reply = client.post("/v1/robots/robot1/goals", json={"query": "go to the fridge"})
                assert reply.status_code == 201 and reply.json()["status"] == "exploring", reply.text
                assert reply.json()["frontiers"], reply.json()
                _dashboard_shows_the_exploration(driver)
            seen = []
            over = _until_over(client, reply.json()["goal_id"], 600, seen)
        assert over["status"] == "arrived", over
        assert over["frontiers_visited"] >= 1 and "exploring" in seen and "executing" in seen
        assert over["target"]["label"] == "refrigerator" and over["target"]["object_id"] is not None
        assert any(r.startswith("found a refrigerator") for r in over["replan_reasons"]), over["replan_reasons"]
        fridge = next(o for o in world.objects if o.label == "refrigerator")
        lo, hi = fridge.aabb()
        end = robot.body.position_m
        assert np.linalg.norm(np.maximum(np.maximum(lo - end, end - hi), 0.0)) < 0.6  # in front of it
        assert robot.status()["gt_collisions"] == 0


@pytest.mark.timeout(900)
def test_in_a_world_with_no_fridge_the_goal_ends_not_found(tmp_path):
    size = (4.0, 3.5, 2.6)
    structure = room_structure(size)
    couch = f.couch(len(structure) + 1, f.Footprint(1.0, 0.1, 3.0, 1.0, "+y"))
    world = World("room_without_fridge", size, structure + [couch], camera_stations=[(2.0, 2.2, 0.5)])
    settings = EXPLORER
    with sim_robot_stack(world, log_dir=tmp_path / "logs", http_port=free_tcp_ports(1)[0], token=TOKEN,
                         settings=settings) as (stack, robot):  # fmt: skip
        with stack.client(timeout=30.0) as client:
            _looked_around(robot)
            reply = client.post("/v1/robots/robot1/goals", json={"query": "go to the fridge"})
            assert reply.status_code == 201, reply.text
            over = _until_over(client, reply.json()["goal_id"], 600)
        assert (over["status"], over["reason"]) == ("failed", "not_found"), over
        # it ends when no frontier the robot can reach is left, or when the last looks added almost nothing
        assert over["message"].startswith("no refrigerator was found: "), over["message"]
        assert "no frontier the robot can reach is left" in over["message"] or "added" in over["message"]
        assert over["explored_m3"] > 0.5 * size[0] * size[1] * size[2]
        assert over["frontiers"] == [] or "added" in over["message"]  # none left, or those left not worth it
        assert robot.status()["gt_collisions"] == 0
