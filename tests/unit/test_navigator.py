"""The navigator (services/navigator/navigator.py) in this process, behind the gateway's routes,
over the fleet held in memory whose plans and trajectory checks the planner's own code answers
(tests/gateway_fleet.py): every change of a goal's state (liftnav/goal_record.py TRANSITIONS) is
made here by a test that asserts the goal's steps; the last test checks that they cover them all."""

import time

import numpy as np
import pytest

from liftnav.distance_field import SurfaceDistanceField
from liftnav.goal_record import TRANSITIONS, GoalState
from liftnav.messages import GoalProgress, MapSlices, PeopleSeen, PersonSeen
from liftnav.polyline import resample
from services.navigator.goal_store import GoalStore
from services.navigator.navigator import Mission, stalled
from services.navigator.settings import MissionParams
from tests.conftest import box_room_states, pillar_object
from tests.gateway_fleet import InProcessFleet, app_client
from tests.stack_fixture import until
from tests.unit.test_gateway_routes import HEADERS, settings

START = [0.5, 1.25, 0.75]
A, P, H, X, E, R, F, C = ("accepted", "planning", "handed_over", "exploring", "executing", "arrived", "failed",
                          "canceled")  # fmt: skip
# The steps each test below asserts a goal takes (a replan, a frontier: a step of its own).
STEPS = {
    "replanned_flown_arrived": [A, P, H, H, E, E, R],
    "explored_found_stopped": [A, P, X, X, H, F],
    "exploring_canceled": [A, P, X, C],
    "handed_over_canceled": [A, P, H, C],
    "executing_replaced": [A, P, H, E, C],
    "no_frontier": [A, P, F],
    "exploring_robot_silent": [A, P, X, F],
    "executing_stopped": [A, P, H, E, F],
    "navigator_restarted": [A, F],
}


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


def _progress(fleet, goal_id: str, state: str = "executing", position=START) -> None:
    """What the robot says of the goal's trajectory."""
    fleet.navigator.on_progress(GoalProgress(
        robot_id="robot1", goal_id=goal_id, stamp_ns=time.time_ns(), state=state,
        distance_remaining_m=0.0 if state == "arrived" else 2.0, eta_s=0.0 if state == "arrived" else 3.0,
        position_world_m=tuple(position)))  # fmt: skip


def _goal(client, goal_id: str) -> dict:
    return client.get(f"/v1/robots/robot1/goals/{goal_id}", headers=HEADERS).json()


def _post(client, body: dict) -> dict:
    reply = client.post("/v1/robots/robot1/goals", json=body, headers=HEADERS)
    assert reply.status_code == 201, reply.text
    return reply.json()


def _box_on(points: np.ndarray, at: float) -> np.ndarray:
    """The box room's states with a box dropped on the trajectory, `at` of its points along."""
    blocked_at = points[int(at * len(points))]
    states = box_room_states()
    lo, hi = (((blocked_at + offset) / 0.05).astype(int) for offset in (-0.12, 0.12))  # the map's origin: 0
    states[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1, lo[2] : hi[2] + 1] = MapSlices.OCCUPIED
    return states


def test_a_box_on_the_trajectory_ahead_in_a_newer_map_is_planned_around_then_flown_to_the_end(client, fleet):
    goal = _post(client, {"position": [2.6, 1.25, 0.75]})
    goal_id = goal["goal_id"]
    assert goal["status"] == "handed_over" and len(fleet.trajectories) == 1, goal
    fleet.mapped("robot1", _box_on(np.array(goal["trajectory"]["points"]), 0.75), version=2)
    replanned = until(lambda: (g := _goal(client, goal_id))["replans"] and g, 5, "a replan")
    assert replanned["status"] == "handed_over" and len(fleet.trajectories) == 2  # the robot has not said it flies
    assert "closer than the robot radius 0.1 m" in replanned["replan_reasons"][0], replanned["replan_reasons"]
    assert "map version 2" in replanned["replan_reasons"][0]
    robot_map = fleet.maps.get("robot1")
    field = SurfaceDistanceField(robot_map.distance_m, robot_map.origin_world_m, robot_map.cell_size_m)
    new_points = fleet.trajectories[-1].points_world_m.to_array()
    assert field.sample(resample(new_points, 0.02))[0].min() >= 0.1  # around the box, keeping r
    assert fleet.plans[-1].start_velocity_world_mps == (0.0, 0.0, 0.0)  # from the robot's state: at rest here
    fleet.mapped("robot1", robot_map.states, version=3)  # the same map again: the new trajectory keeps r in it
    until(lambda: fleet.navigator.checked_versions(goal_id)[0] == 3, 5, "map version 3 checked")
    assert _goal(client, goal_id)["replans"] == 1
    _progress(fleet, goal_id)
    until(lambda: _goal(client, goal_id)["status"] == "executing", 5, "executing")
    fleet.mapped("robot1", _box_on(new_points, 0.5), version=4)  # and another box, while it flies
    flying = until(lambda: (g := _goal(client, goal_id))["replans"] == 2 and g, 5, "a second replan")
    assert flying["status"] == "executing" and "map version 4" in flying["replan_reasons"][1]
    _progress(fleet, goal_id, "arrived", position=flying["goal_position"])
    arrived = until(lambda: (g := _goal(client, goal_id))["status"] == "arrived" and g, 5, "arrived")
    assert arrived["message"].startswith("arrived at") and fleet.navigator.checked_versions(goal_id) is None
    assert fleet.statuses(goal_id) == STEPS["replanned_flown_arrived"]


def test_a_target_moved_in_a_newer_lift_is_replanned_for(client, fleet):
    goal = _post(client, {"query": "go to the tv"})
    moved = pillar_object(id=4, label="tv", centroid_world_m=(1.5, 1.25, 0.75), aabb_min_world_m=(1.25, 1.0, 0.0),
                          aabb_max_world_m=(1.75, 1.5, 1.5))  # fmt: skip
    fleet.objects_seen("robot1", [moved], version=2)  # unchanged: nothing to do
    until(lambda: fleet.navigator.checked_versions(goal["goal_id"])[1] == 2, 5, "registry version 2 checked")
    assert _goal(client, goal["goal_id"])["replans"] == 0
    moved = pillar_object(id=4, label="tv", centroid_world_m=(1.5, 1.85, 0.75), aabb_min_world_m=(1.25, 1.6, 0.0),
                          aabb_max_world_m=(1.75, 2.1, 1.5))  # fmt: skip
    fleet.objects_seen("robot1", [moved], version=3)
    replanned = until(lambda: (g := _goal(client, goal["goal_id"]))["replans"] and g, 5, "a replan")
    assert replanned["replan_reasons"] == ["the tv (object 4) moved 0.60 m in a newer lift"]
    assert fleet.plans[-1].goal_object.centroid_world_m == (1.5, 1.85, 0.75)


def test_a_target_the_lifter_removed_ends_the_goal_target_gone_and_brakes_the_robot(client, fleet):
    goal = _post(client, {"query": "go to the tv"})
    fleet.objects_seen("robot1", [o for o in fleet.registries["robot1"].objects if o.id != 4], version=2)
    failed = until(lambda: (g := _goal(client, goal["goal_id"]))["status"] == "failed" and g, 5, "the goal ended")
    assert failed["reason"] == "target_gone"
    assert "the tv (object 4) is no longer in robot1's registry" in failed["message"]
    assert ("robot1", goal["goal_id"]) in fleet.cancels


def _unexplored(fleet) -> None:
    states = box_room_states(pillar=False)
    states[40:, :, :] = MapSlices.UNKNOWN  # beyond x = 2 m nothing is known yet
    fleet.mapped("robot1", states)


def test_a_class_not_seen_yet_is_explored_for_until_the_lifter_holds_one(client, fleet):
    _unexplored(fleet)
    goal = _post(client, {"query": "go to the fridge"})
    assert goal["status"] == "exploring" and goal["target"] == {"object_id": None, "label": "refrigerator",
                                                                "position": None}, goal  # fmt: skip
    (leg,) = fleet.trajectories
    viewpoint = leg.points_world_m.to_array()[-1]
    assert leg.look_around_at_end and 1.5 <= viewpoint[0] < 2.0  # at the edge of the known, inside it
    assert goal["frontiers"] and goal["explored_m3"] == pytest.approx(40 * 50 * 30 * 0.05**3)
    assert fleet.plans[0].goal_mode == "explore" and fleet.plans[0].explore_band_world_m == (0.25, 1.25)
    # it looked around there: the next frontier is looked for from it, with that viewpoint visited
    fleet.robot_at("robot1", viewpoint)
    _progress(fleet, goal["goal_id"], "arrived", position=viewpoint)
    until(lambda: len(fleet.trajectories) == 2, 5, "the next frontier's leg")
    assert fleet.plans[-1].visited_world_m == [tuple(viewpoint)]
    assert _goal(client, goal["goal_id"])["frontiers_visited"] == 1
    # the lifter now holds one: the goal goes there
    fridge = pillar_object(id=9, label="refrigerator")
    fleet.objects_seen("robot1", [pillar_object(id=4, label="tv"), fridge], version=2)
    found = until(lambda: (g := _goal(client, goal["goal_id"]))["status"] == "handed_over" and g, 5, "the fridge")
    assert found["target"]["object_id"] == 9 and found["replan_reasons"] == [
        "found a refrigerator (object 9) while exploring"
    ]
    assert not fleet.trajectories[-1].look_around_at_end and fleet.plans[-1].goal_object.id == 9
    _progress(fleet, goal["goal_id"], "stopped")  # the robot gave up on its own
    stopped = until(lambda: (g := _goal(client, goal["goal_id"]))["status"] == "failed" and g, 5, "failed")
    assert (stopped["reason"], stopped["message"]) == ("stopped", "the robot stopped short of the goal")
    assert fleet.statuses(goal["goal_id"]) == STEPS["explored_found_stopped"]


def test_with_no_frontier_left_an_exploration_ends_not_found(client, fleet):
    goal = _post(client, {"query": "the fridge"})
    assert (goal["status"], goal["reason"], goal["frontiers"]) == ("failed", "not_found", [])
    assert "no refrigerator was found" in goal["message"] and "0 frontiers were looked around at" in goal["message"]
    assert fleet.statuses(goal["goal_id"]) == STEPS["no_frontier"]


def test_an_exploring_robot_that_reports_no_progress_fails_the_goal():
    fleet = InProcessFleet(mission=MissionParams(silent_robot_s=0.5))
    fleet.robot_at("robot1", START)
    fleet.objects_seen("robot1", [])
    _unexplored(fleet)
    with app_client(fleet, settings()) as client:
        goal = _post(client, {"query": "go to the fridge"})
        silent = until(lambda: (g := _goal(client, goal["goal_id"]))["status"] == "failed" and g, 5, "failed")
    assert silent["reason"] == "robot_silent" and "reported no progress" in silent["message"]
    assert fleet.cancels == []  # nothing to brake: it never flew
    assert fleet.statuses(goal["goal_id"]) == STEPS["exploring_robot_silent"]


def test_cancels_brake_the_robot_and_a_new_goal_replaces_the_one_it_flies(client, fleet):
    handed = _post(client, {"position": [2.6, 1.25, 0.75]})
    canceled = client.post(f"/v1/robots/robot1/goals/{handed['goal_id']}/cancel", headers=HEADERS)
    assert canceled.status_code == 200 and canceled.json()["message"] == "canceled after handed_over"
    assert fleet.cancels == [("robot1", handed["goal_id"])]
    again = client.post(f"/v1/robots/robot1/goals/{handed['goal_id']}/cancel", headers=HEADERS)
    assert again.status_code == 409 and "already canceled; there is nothing to cancel" in again.json()["detail"]
    unknown = client.post("/v1/robots/robot1/goals/nosuchgoal/cancel", headers=HEADERS)
    assert unknown.status_code == 404 and unknown.json()["detail"] == "robot 'robot1' has no goal 'nosuchgoal'."

    flying = _post(client, {"position": [2.6, 1.25, 0.75]})
    _progress(fleet, flying["goal_id"])
    until(lambda: _goal(client, flying["goal_id"])["status"] == "executing", 5, "executing")
    replacing = _post(client, {"query": "go to the tv"})
    replaced = _goal(client, flying["goal_id"])
    assert replaced["status"] == "canceled" and replaced["message"] == f"replaced by goal {replacing['goal_id']}"
    assert fleet.cancels[-1] == ("robot1", flying["goal_id"])
    _progress(fleet, replacing["goal_id"])
    until(lambda: _goal(client, replacing["goal_id"])["status"] == "executing", 5, "executing")
    _progress(fleet, replacing["goal_id"], "stopped")
    assert until(lambda: _goal(client, replacing["goal_id"])["reason"] == "stopped", 5, "stopped")

    _unexplored(fleet)
    exploring = _post(client, {"query": "go to the fridge"})
    assert client.post(f"/v1/robots/robot1/goals/{exploring['goal_id']}/cancel", headers=HEADERS).status_code == 200
    assert fleet.statuses(handed["goal_id"]) == STEPS["handed_over_canceled"]
    assert fleet.statuses(flying["goal_id"]) == STEPS["executing_replaced"]
    assert fleet.statuses(replacing["goal_id"]) == STEPS["executing_stopped"]
    assert fleet.statuses(exploring["goal_id"]) == STEPS["exploring_canceled"]


def test_a_goal_the_navigators_restart_caught_before_its_end_fails_and_its_robot_is_braked(tmp_path):
    path = tmp_path / "goals.sqlite"
    store = GoalStore(path=path)
    accepted = store.create("robot1", "go to the tv")
    flown = store.create("robot1", None)
    store.save(flown.changed(status=GoalState.PLANNING))
    store.save(store.get(flown.goal_id).changed(status=GoalState.HANDED_OVER))
    store.close()
    reopened = GoalStore(path=path)
    failed = reopened.get(accepted.goal_id)
    assert (failed.status, failed.reason) == ("failed", "navigator_restarted")
    assert failed.message == "the navigator restarted while this goal was accepted; send it again"
    assert [g.goal_id for g in reopened.interrupted] == [flown.goal_id]  # the one its robot may fly: braked
    reopened.close()
    assert [accepted.status, failed.status] == STEPS["navigator_restarted"]


def test_the_tests_here_make_every_change_of_state_the_state_machine_has():
    made = {(a, b) for steps in STEPS.values() for a, b in zip(steps, steps[1:])}
    machine = {(str(a), str(b)) for a, afters in TRANSITIONS.items() for b in afters}
    assert made == machine, f"not made here: {sorted(machine - made)}; not in the machine: {sorted(made - machine)}"


def test_exploring_stops_when_the_last_looks_added_almost_nothing():
    params = MissionParams()
    mission = Mission("g1", "robot1", "explore", label="refrigerator")
    mission.explored_m3 = [10.0, 20.0, 30.0, 30.5, 30.7, 30.8, 30.9, 31.0, 31.1, 31.2, 31.3]  # 8 legs: +1.3, 4.2 %
    assert stalled(mission, params) is None
    mission.explored_m3 += [31.35, 31.4, 31.45]  # 8 legs: +0.65 m3, 2.1 %: go on
    assert stalled(mission, params) is None
    mission.explored_m3.append(31.5)  # 8 legs: +0.6 m3, 1.9 %
    said = stalled(mission, params)
    assert said.startswith("the last 8 frontiers looked around at added 0.60 m3 to the 31.5 m3 explored"), said
    assert stalled(Mission("g2", "robot1", "explore", label="tv"), params) is None  # nothing explored yet


def test_a_change_the_state_machine_does_not_have_is_refused():
    from liftnav.goal_record import GoalRecord, IllegalTransition

    record = GoalRecord(goal_id="g1", robot_id="robot1", status=GoalState.ARRIVED, created_ns=1)
    with pytest.raises(IllegalTransition, match="a goal that is arrived cannot become executing"):
        record.changed(status=GoalState.EXECUTING)
    planning = record.model_copy(update={"status": GoalState.PLANNING})
    with pytest.raises(IllegalTransition, match="cannot become canceled"):  # a cancel waits for the first leg
        planning.changed(status=GoalState.CANCELED)


def test_a_goal_for_a_robot_whose_pose_the_navigator_has_not_heard_is_refused_and_not_recorded(client, fleet):
    from liftnav.goal_record import REFUSALS, NavigateRequest

    reply = fleet.navigator.navigate(NavigateRequest(robot_id="robot9", position=(1.0, 1.0, 0.75)))
    assert reply.refusal == "no_pose" and REFUSALS[reply.refusal] == 503 and reply.record is None
    assert "has no pose of robot 'robot9' yet" in reply.message and fleet.goal_store.for_robot("robot9") == []


def test_a_person_who_steps_onto_the_trajectory_ahead_makes_it_replan_around_them(client, fleet):
    """No new map version (the mapper keeps people out of it): the people's list changing is
    reason enough for the navigator to check the trajectory ahead, and the planner plans around
    the person it was told of."""
    goal = _post(client, {"position": [2.6, 1.25, 0.75]})
    goal_id, points = goal["goal_id"], np.array(goal["trajectory"]["points"])
    middle = points[len(points) // 2]
    now_ns = time.time_ns()
    person = PersonSeen(centre_world_m=tuple(middle[:2]), radius_m=0.2, z_range_m=(0.0, 1.5), stamp_ns=now_ns)
    fleet.people.on_people("", PeopleSeen(robot_id="robot1", stamp_ns=now_ns, people=[person]))
    replanned = until(lambda: (g := _goal(client, goal_id))["replans"] and g, 5, "a replan around the person")
    assert "or a person seen there" in replanned["replan_reasons"][0], replanned["replan_reasons"]
    around = fleet.trajectories[-1].points_world_m.to_array()
    assert np.min(np.hypot(*(around[:, :2] - middle[:2]).T)) >= 0.2 + 0.1 + 0.1 - 0.02  # radius, margin, robot r


def _surface_by_start() -> np.ndarray:
    """The box room with a box 5 cm off the robot's start (START): a surface newly seen within
    the robot radius of it, as a ghost the map has not cleared yet."""
    states = box_room_states()
    states[11:14, 24:27, 14:17] = MapSlices.OCCUPIED  # x 0.55-0.70 m: START is at x 0.5 m
    return states


def test_a_surface_newly_seen_beside_the_robot_holds_it_until_a_newer_map_clears_it(client, fleet):
    goal = _post(client, {"position": [2.6, 1.25, 0.75]})
    goal_id = goal["goal_id"]
    _progress(fleet, goal_id)
    until(lambda: _goal(client, goal_id)["status"] == "executing", 5, "executing")
    fleet.mapped("robot1", _surface_by_start(), version=2)
    held = until(lambda: (g := _goal(client, goal_id))["message"].startswith("holding: ") and g, 5, "a hold")
    assert held["status"] == "executing" and "closer than the robot radius 0.1 m" in held["message"], held
    assert fleet.cancels == [("robot1", goal_id)] and len(fleet.trajectories) == 1  # braked, nothing new to fly
    _progress(fleet, goal_id, "stopped")  # the robot braked as told: it holds, it has not given up
    fleet.mapped("robot1", box_room_states(), version=3)  # the ghost cleared
    flown = until(lambda: len(fleet.trajectories) == 2 and _goal(client, goal_id), 5, "a trajectory from the hold")
    assert flown["status"] == "executing" and flown["reason"] is None, flown
    assert "held" in flown["replan_reasons"][-1] and "a newer map may have cleared it" in flown["replan_reasons"][-1]
    assert F not in fleet.statuses(goal_id) and fleet.cancels == [("robot1", goal_id)]


def test_a_start_still_blocked_when_the_hold_is_over_fails_the_goal_start_blocked(client, fleet):
    fleet.navigator.params = fleet.navigator.params.model_copy(update={"blocked_hold_s": 1.0})
    goal = _post(client, {"position": [2.6, 1.25, 0.75]})
    goal_id = goal["goal_id"]
    _progress(fleet, goal_id)
    until(lambda: _goal(client, goal_id)["status"] == "executing", 5, "executing")
    fleet.mapped("robot1", _surface_by_start(), version=2)
    failed = until(lambda: (g := _goal(client, goal_id))["status"] == "failed" and g, 10, "the hold's end")
    assert failed["reason"] == "start_blocked" and failed["message"].endswith("for the 1 s the robot held"), failed
    assert len(fleet.trajectories) == 1 and fleet.cancels[0] == ("robot1", goal_id)
