"""The navigator (services/gateway/navigator.py) in this process, over the fleet held in memory
whose plans the planner's own code answers (tests/gateway_fleet.py): a goal whose trajectory a
newer map blocks is replanned around it, a target a newer lift moved is replanned for, and a
class not seen yet is explored for, frontier by frontier, until the lifter holds one."""

import time

import numpy as np
import pytest

from liftnav.distance_field import SurfaceDistanceField
from liftnav.messages import GoalProgress, MapSlices
from liftnav.polyline import resample
from services.gateway.navigator import Mission, _stalled
from tests.conftest import box_room_states, pillar_object
from tests.gateway_fleet import InProcessFleet, app_client
from tests.stack_fixture import until
from tests.unit.test_gateway_routes import HEADERS, settings

START = [0.5, 1.25, 0.75]


@pytest.fixture
def fleet() -> InProcessFleet:
    fleet = InProcessFleet()
    fleet.robot_at("robot1", START)
    fleet.mapped("robot1", box_room_states())
    fleet.objects_seen("robot1", [pillar_object(id=4, label="tv")])
    return fleet


@pytest.fixture
def client(fleet):
    with app_client(fleet, settings()) as client:
        yield client


def _executing(client, goal_id: str, position=START) -> None:
    """What the robot says as it starts flying the goal's trajectory."""
    client.app.state.navigator.on_progress(GoalProgress(
        robot_id="robot1", goal_id=goal_id, stamp_ns=time.time_ns(), state="executing", distance_remaining_m=2.0,
        eta_s=3.0, position_world_m=tuple(position)))  # fmt: skip


def _goal(client, goal_id: str) -> dict:
    return client.get(f"/v1/robots/robot1/goals/{goal_id}", headers=HEADERS).json()


def test_a_box_on_the_trajectory_ahead_in_a_newer_map_is_planned_around(client, fleet):
    goal = client.post("/v1/robots/robot1/goals", json={"position": [2.6, 1.25, 0.75]}, headers=HEADERS).json()
    assert goal["status"] == "succeeded", goal
    _executing(client, goal["goal_id"])
    until(lambda: _goal(client, goal["goal_id"])["status"] == "executing", 5, "executing")
    points = np.array(goal["trajectory"]["points"])
    blocked_at = points[int(0.75 * len(points))]  # a box dropped on the way, past the pillar
    states = box_room_states()
    lo, hi = (((blocked_at + offset) / 0.05).astype(int) for offset in (-0.12, 0.12))  # the map's origin: 0
    states[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1, lo[2] : hi[2] + 1] = MapSlices.OCCUPIED
    fleet.mapped("robot1", states, version=2)
    replanned = until(lambda: (g := _goal(client, goal["goal_id"]))["replans"] and g, 5, "a replan")
    assert replanned["status"] == "executing" and len(fleet.trajectories) == 2
    assert "closer than the robot radius 0.1 m" in replanned["replan_reasons"][0], replanned["replan_reasons"]
    assert "map version 2" in replanned["replan_reasons"][0]
    robot_map = fleet.maps.get("robot1")
    field = SurfaceDistanceField(robot_map.distance_m, robot_map.origin_world_m, robot_map.cell_size_m)
    new_points = fleet.trajectories[-1].points_world_m.to_array()
    assert field.sample(resample(new_points, 0.02))[0].min() >= 0.1  # around the box, keeping r
    assert fleet.plans[-1].start_velocity_world_mps == (0.0, 0.0, 0.0)  # from the robot's state: at rest here
    fleet.mapped("robot1", states, version=3)  # the same map again: the new trajectory keeps r in it
    navigator = client.app.state.navigator
    until(lambda: navigator.checked_versions(goal["goal_id"])[0] == 3, 5, "map version 3 checked")
    assert _goal(client, goal["goal_id"])["replans"] == 1


def test_a_target_moved_in_a_newer_lift_is_replanned_for(client, fleet):
    goal = client.post("/v1/robots/robot1/goals", json={"query": "go to the tv"}, headers=HEADERS).json()
    _executing(client, goal["goal_id"])
    moved = pillar_object(id=4, label="tv", centroid_world_m=(1.5, 1.25, 0.75), aabb_min_world_m=(1.25, 1.0, 0.0),
                          aabb_max_world_m=(1.75, 1.5, 1.5))  # fmt: skip
    fleet.objects_seen("robot1", [moved], version=2)  # unchanged: nothing to do
    navigator = client.app.state.navigator
    until(lambda: navigator.checked_versions(goal["goal_id"])[1] == 2, 5, "registry version 2 checked")
    assert _goal(client, goal["goal_id"])["replans"] == 0
    moved = pillar_object(id=4, label="tv", centroid_world_m=(1.5, 1.85, 0.75), aabb_min_world_m=(1.25, 1.6, 0.0),
                          aabb_max_world_m=(1.75, 2.1, 1.5))  # fmt: skip
    fleet.objects_seen("robot1", [moved], version=3)
    replanned = until(lambda: (g := _goal(client, goal["goal_id"]))["replans"] and g, 5, "a replan")
    assert replanned["replan_reasons"] == ["the tv (object 4) moved 0.60 m in a newer lift"]
    assert fleet.plans[-1].goal_object.centroid_world_m == (1.5, 1.85, 0.75)


def test_a_class_not_seen_yet_is_explored_for_until_the_lifter_holds_one(client, fleet):
    states = box_room_states(pillar=False)
    states[40:, :, :] = MapSlices.UNKNOWN  # beyond x = 2 m nothing is known yet
    fleet.mapped("robot1", states)
    goal = client.post("/v1/robots/robot1/goals", json={"query": "go to the fridge"}, headers=HEADERS).json()
    assert goal["status"] == "exploring" and goal["target"] == {"object_id": None, "label": "refrigerator",
                                                                "position": None}, goal  # fmt: skip
    (leg,) = fleet.trajectories
    viewpoint = leg.points_world_m.to_array()[-1]
    assert leg.look_around_at_end and 1.5 <= viewpoint[0] < 2.0  # at the edge of the known, inside it
    assert goal["frontiers"] and goal["explored_m3"] == pytest.approx(40 * 50 * 30 * 0.05**3)
    assert fleet.plans[0].goal_mode == "explore" and fleet.plans[0].explore_band_world_m == (0.25, 1.25)
    # it looked around there: the next frontier is looked for from it, with that viewpoint visited
    fleet.robot_at("robot1", viewpoint)
    client.app.state.navigator.on_progress(GoalProgress(
        robot_id="robot1", goal_id=goal["goal_id"], stamp_ns=time.time_ns(), state="arrived", distance_remaining_m=0,
        eta_s=0, position_world_m=tuple(viewpoint)))  # fmt: skip
    until(lambda: len(fleet.trajectories) == 2, 5, "the next frontier's leg")
    assert fleet.plans[-1].visited_world_m == [tuple(viewpoint)]
    assert _goal(client, goal["goal_id"])["frontiers_visited"] == 1
    # the lifter now holds one: the goal goes there
    fridge = pillar_object(id=9, label="refrigerator")
    fleet.objects_seen("robot1", [pillar_object(id=4, label="tv"), fridge], version=2)
    found = until(lambda: (g := _goal(client, goal["goal_id"]))["status"] == "executing" and g, 5, "the fridge found")
    assert found["target"]["object_id"] == 9 and found["replan_reasons"] == [
        "found a refrigerator (object 9) while exploring"
    ]
    assert not fleet.trajectories[-1].look_around_at_end and fleet.plans[-1].goal_object.id == 9


def test_with_no_frontier_left_an_exploration_ends_not_found(client, fleet):
    goal = client.post("/v1/robots/robot1/goals", json={"query": "the fridge"}, headers=HEADERS).json()
    assert (goal["status"], goal["reason"], goal["frontiers"]) == ("failed", "not_found", [])
    assert "no refrigerator was found" in goal["message"] and "0 frontiers were looked around at" in goal["message"]


def test_exploring_stops_when_the_last_looks_added_almost_nothing():
    mission = Mission("g1", "robot1", "explore", label="refrigerator")
    mission.explored_m3 = [10.0, 20.0, 30.0, 30.5, 30.7, 30.8, 30.9, 31.0, 31.1, 31.2, 31.3]  # 8 legs: +1.3, 4.2 %
    assert _stalled(mission) is None
    mission.explored_m3 += [31.35, 31.4, 31.45]  # 8 legs: +0.65 m3, 2.1 %: go on
    assert _stalled(mission) is None
    mission.explored_m3.append(31.5)  # 8 legs: +0.6 m3, 1.9 %
    said = _stalled(mission)
    assert said.startswith("the last 8 frontiers looked around at added 0.60 m3 to the 31.5 m3 explored"), said
    assert _stalled(Mission("g2", "robot1", "explore", label="tv")) is None  # nothing explored yet
