"""The gateway's routes in this process (FastAPI's TestClient), the bus client replaced at its
dependency by a fleet held in memory whose plans the planner's own code answers
(tests/gateway_fleet.py). The same routes over a real bus: tests/e2e."""

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from liftnav.robot_description import RobotDescription
from liftnav.tokens import TokenGrant
from services.gateway.app import create_app
from services.gateway.settings import GatewaySettings
from tests.conftest import box_room_states, object_instance, pillar_object
from tests.gateway_fleet import InProcessFleet, PlannerDown, app_client
from tests.stack_fixture import until

WRITE, READ = "write-token-0123456789", "read-token-0123456789"
HEADERS = {"Authorization": f"Bearer {WRITE}"}
PILLAR_TV = pillar_object(id=4, label="tv")


def settings() -> GatewaySettings:
    return GatewaySettings(
        tokens=[TokenGrant(name="ops", token=WRITE, scope="write"), TokenGrant(name="viewer", token=READ, scope="read")]
    )


@pytest.fixture
def fleet() -> InProcessFleet:
    fleet = InProcessFleet()
    fleet.robot_at("robot1", [0.5, 1.25, 0.75])
    fleet.mapped("robot1", box_room_states())
    fleet.objects_seen("robot1", [PILLAR_TV, object_instance(id=7, label="chair", centroid_world_m=(2.5, 0.5, 0.5))])
    return fleet


@pytest.fixture
def client(fleet):
    with app_client(fleet, settings()) as client:
        yield client


def test_go_to_the_tv_plans_a_verified_trajectory_and_hands_it_to_the_robot(client, fleet):
    reply = client.post("/v1/robots/robot1/goals", json={"query": "go to the tv"}, headers=HEADERS)
    assert reply.status_code == 201, reply.text
    goal = reply.json()
    assert goal["status"] == "handed_over" and goal["target"] == {
        "object_id": 4,
        "label": "tv",
        "position": [1.5, 1.25, 0.75],
    }
    assert goal["planner"] == "fast" and goal["fallback_reason"] is None and goal["verified"] is True
    assert goal["nav2_error_code"] == 0 and goal["min_clearance_m"] >= 0.1
    points = np.array(goal["trajectory"]["points"])
    np.testing.assert_allclose(points[0], [0.5, 1.25, 0.75])
    assert points[-1][0] < 1.25  # stopped in front of the tv's box, on the robot's side
    assert [t.goal_id for t in fleet.trajectories] == [goal["goal_id"]]
    assert fleet.plans[0].goal_object.id == 4 and fleet.plans[0].goal_mode == "approach"
    again = client.get(f"/v1/robots/robot1/goals/{goal['goal_id']}", headers=HEADERS).json()
    assert again["status"] == "handed_over" and again["trajectory"] == goal["trajectory"]
    metrics = client.get("/metrics", headers=HEADERS).text
    assert 'liftnav_plan_seconds_count{outcome="succeeded",planner="fast"} 1.0' in metrics


@pytest.mark.parametrize(
    ("body", "status", "sentence"),
    [
        ({"query": "go to the spaceship"}, 404, "'go to the spaceship' names no object class LiftNav knows"),
        ({"object_id": 99}, 404, "robot 'robot1' has no object 99; known labels: chair, tv."),
        ({"query": "tv", "position": [1, 1, 1]}, 422, "the request is invalid"),
    ],
)
def test_goals_that_cannot_be_planned_get_a_sentence_to_act_on(client, fleet, body, status, sentence):
    reply = client.post("/v1/robots/robot1/goals", json=body, headers=HEADERS)
    assert reply.status_code == status and sentence in reply.json()["detail"], reply.text
    assert fleet.plans == [] and fleet.trajectories == []


def test_a_missing_object_is_no_goal_and_a_removed_one_says_why(client, fleet):
    from liftnav.messages import ObjectChange

    missing_tv = PILLAR_TV.model_copy(update={"state": "missing", "missing_since_ns": 5})
    fleet.objects_seen("robot1", [missing_tv], version=2)
    for body in ({"query": "go to the tv"}, {"object_id": 4}):
        reply = client.post("/v1/robots/robot1/goals", json=body, headers=HEADERS)
        assert reply.status_code == 409, reply.text
        assert "the tv (object 4) is missing: robot1 saw its place empty" in reply.json()["detail"]
    listed = client.get("/v1/robots/robot1/objects", headers=HEADERS).json()
    assert [(o["id"], o["state"]) for o in listed] == [(4, "missing")]

    fleet.objects_seen("robot1", [], version=3)
    gone = "missing for 5.0 s: not detected in the 16 frames that showed its place"
    fleet.changed(ObjectChange(robot_id="robot1", object_id=4, label="tv", kind="removed", stamp_ns=9,
                               position_world_m=(1.5, 1.25, 0.75), evidence=gone))  # fmt: skip
    reply = client.post("/v1/robots/robot1/goals", json={"object_id": 4}, headers=HEADERS)
    assert reply.status_code == 404 and f"has no object 4 any more: it was removed ({gone})" in reply.json()["detail"]
    (change,) = client.get("/v1/robots/robot1/objects/4/history", headers=HEADERS).json()
    assert (change["kind"], change["evidence"], change["position"]) == ("removed", gone, [1.5, 1.25, 0.75])
    unknown = client.get("/v1/robots/robot1/objects/99/history", headers=HEADERS)
    assert unknown.status_code == 404 and "never held object 99" in unknown.json()["detail"]
    assert fleet.plans == []


def test_a_position_outside_the_map_is_a_422_with_the_planners_sentence_and_recorded_failed(client, fleet):
    """The planner checks the extent (the gateway has no map check of its own)."""
    reply = client.post("/v1/robots/robot1/goals", json={"position": [9.0, 1.0, 0.5]}, headers=HEADERS)
    assert reply.status_code == 422, reply.text
    assert "the goal [9.0, 1.0, 0.5] lies outside the map" in reply.json()["detail"]
    (record,) = client.get("/v1/robots/robot1/goals", headers=HEADERS).json()
    assert (record["status"], record["reason"], record["nav2_error_code"]) == ("failed", "goal_outside_map", 204)
    assert fleet.trajectories == []


def test_a_class_not_seen_yet_is_explored_for_and_not_found_in_a_map_without_frontiers(client, fleet):
    goal = client.post("/v1/robots/robot1/goals", json={"query": "go to the fridge"}, headers=HEADERS).json()
    assert (goal["status"], goal["reason"], goal["target"]["label"]) == ("failed", "not_found", "refrigerator")
    assert goal["message"].startswith("no refrigerator was found: no frontier the robot can reach is left")
    assert goal["explored_m3"] > 0 and fleet.plans[0].goal_mode == "explore" and fleet.trajectories == []


def test_an_unknown_robot_a_missing_token_and_a_read_token_are_refused(client):
    unknown = client.post("/v1/robots/ghost/goals", json={"query": "tv"}, headers=HEADERS)
    assert unknown.status_code == 404
    assert unknown.json()["detail"] == "robot 'ghost' is unknown: it has published no pose. Known robots: robot1."
    assert client.post("/v1/robots/robot1/goals", json={"query": "tv"}).status_code == 401
    read_only = client.post(
        "/v1/robots/robot1/goals", json={"query": "tv"}, headers={"Authorization": f"Bearer {READ}"}
    )
    assert read_only.status_code == 403
    assert client.get("/v1/robots/robot1/objects", headers={"Authorization": f"Bearer {READ}"}).status_code == 200


def test_with_no_planner_on_the_bus_a_goal_is_a_503_and_recorded_failed(client, fleet):
    fleet.plan = PlannerDown.plan.__get__(fleet)  # the gateway's route lengths and the navigator's legs
    reply = client.post("/v1/robots/robot1/goals", json={"query": "go to the tv"}, headers=HEADERS)
    assert reply.status_code == 503
    assert reply.json()["detail"].endswith("it may be starting or down, try again shortly.")
    (record,) = client.get("/v1/robots/robot1/goals", headers=HEADERS).json()
    assert (record["status"], record["reason"], record["nav2_error_code"]) == ("failed", "planner_unavailable", 200)


def test_a_fallback_is_the_astar_profile_with_its_reason_on_the_goal(client, fleet, monkeypatch):
    from dataclasses import replace

    from services.planner.profiles import PROFILES
    from services.planner.spline_optimizer import FAST
    from tests.unit.test_planning import l_corridor_states

    fleet.mapped("robot1", l_corridor_states())
    fleet.robot_at("robot1", [0.5, 0.475, 0.75])
    monkeypatch.setitem(PROFILES, "fast", replace(FAST, iterations=0, control_spacing_m=3.0, min_control_points=9))
    goal = client.post("/v1/robots/robot1/goals", json={"position": [2.525, 2.5, 0.75]}, headers=HEADERS).json()
    assert goal["status"] == "handed_over" and goal["planner"] == "astar-seed"
    assert goal["fallback_reason"] == "the fast spline came closer than the robot radius to a mapped surface"
    assert fleet.trajectories[0].planner == "astar-seed"


def read_events(lines, count: int) -> list[tuple[str, dict]]:
    events, kind = [], None
    for line in lines:
        if line.startswith("event: "):
            kind = line.removeprefix("event: ")
        elif line.startswith("data: "):
            events.append((kind, json.loads(line.removeprefix("data: "))))
            if len(events) == count:
                return events
    raise AssertionError(f"the stream ended after {events}")


def test_events_stream_the_robots_changes_as_server_sent_events(client, fleet):
    with client.stream("GET", "/v1/events?robot_id=robot1", headers=HEADERS) as stream:
        assert stream.status_code == 200 and stream.headers["content-type"].startswith("text/event-stream")
        assert stream.headers["cache-control"] == "no-cache"
        lines = stream.iter_lines()
        assert next(lines) == ": connected"
        fleet.events.publish("pose", {"robot_id": "robot2", "position": [0, 0, 0]})  # not the robot asked for
        fleet.events.publish("map", {"robot_id": "robot1", "map_version": 8})
        fleet.events.publish("goal", {"robot_id": "robot1", "goal_id": "g1", "status": "handed_over"})
        assert read_events(lines, 2) == [
            ("map", {"robot_id": "robot1", "map_version": 8}),
            ("goal", {"robot_id": "robot1", "goal_id": "g1", "status": "handed_over"}),
        ]
    until(lambda: not fleet.events._clients, 10, "the hub letting go of the closed stream")


def test_the_map_slice_is_at_the_robots_height_unless_asked(client, fleet):
    """The default slice is where the robot flies (a y-up recording's map has no floor at 1.0 m),
    clipped into the map; the height used is in X-Slice-Z-M."""
    import cv2

    at_robot = client.get("/v1/robots/robot1/map.png", headers=HEADERS)
    assert at_robot.status_code == 200 and at_robot.headers["x-slice-z-m"] == "0.750"
    asked = client.get("/v1/robots/robot1/map.png", params={"z_m": 0.2}, headers=HEADERS)
    assert asked.headers["x-slice-z-m"] == "0.200"
    fleet.robot_at("robot1", [0.5, 1.25, 9.0])  # above the map: its top slice
    above = client.get("/v1/robots/robot1/map.png", params={"pixels_per_cell": 1}, headers=HEADERS)
    assert above.headers["x-slice-z-m"] == "1.475"
    image = cv2.imdecode(np.frombuffer(above.content, np.uint8), cv2.IMREAD_GRAYSCALE)
    assert image.shape == (50, 60) and (image == 32).all()  # the ceiling: occupied everywhere
    outside = client.get("/v1/robots/robot1/map.png", params={"z_m": 5.0}, headers=HEADERS)
    assert outside.status_code == 422 and "outside the map, which spans 0.00 to 1.50 m" in outside.json()["detail"]


def test_a_photo_view_of_a_robot_without_a_splatter_is_a_503_that_says_how_to_start_one():
    from liftnav.bus import ZenohSettings, open_session
    from liftnav.messages import RobotPose
    from services.gateway.bus_client import GatewayBus
    from services.gateway.events import EventHub

    session = open_session(ZenohSettings())  # a real bus on which nothing serves gs/render
    try:
        bus = GatewayBus(session, plan_timeout_s=1.0, registry_timeout_s=1.0, events=EventHub(), view_timeout_s=2.0)
        bus._on_pose("", RobotPose(robot_id="robot1", stamp_ns=1, world_from_base=np.eye(4).tolist()))
        app = create_app(settings(), bus)
        with TestClient(app) as client:
            reply = client.get("/v1/robots/robot1/view.png", headers=HEADERS)
            ply = client.get("/v1/robots/robot1/splat.ply", headers=HEADERS)
        bus.close()
    finally:
        session.close()
    assert reply.status_code == 503 and "liftnav up --with splatter" in reply.json()["detail"], reply.text
    assert ply.status_code == 503 and "nothing on the bus serves liftnav/v1/robot1/gs/ply" in ply.json()["detail"]


def test_the_robot_says_which_services_describe_its_body_differently(client, fleet):
    agreeing = RobotDescription().model_dump()
    fleet.service_up("planner", {"robot_id": "*", "robot_descriptions": {"robot1": agreeing}})
    fleet.service_up("mapper", {"robot_id": "robot1", "robot_descriptions": {"robot1": agreeing}})
    assert client.get("/v1/robots/robot1", headers=HEADERS).json()["description_disagreement"] is None
    fleet.service_entries[1]["status"]["robot_descriptions"]["robot1"] = RobotDescription(radius_m=0.2).model_dump()
    said = client.get("/v1/robots/robot1", headers=HEADERS).json()["description_disagreement"]
    assert said.startswith("the services describe robot robot1 differently (body_clearing_radius_m: mapper 0.3, "
                           "planner 0.15; radius_m: mapper 0.2, planner 0.1)"), said  # fmt: skip


def test_the_openapi_schema_gives_a_goals_statuses_as_the_state_machine_has_them(client):
    from liftnav.goal_record import GoalState

    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    assert schemas["GoalState"]["enum"] == [s.value for s in GoalState]
    assert schemas["GoalRecord"]["properties"]["status"] == {"$ref": "#/components/schemas/GoalState"}
