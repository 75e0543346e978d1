"""The gateway's fleet API on the mapped stack (conftest.py): robot status, services, the map as
PNG, trajectories, cancel, Prometheus metrics and the live event stream."""

import re
import time

import pytest

from tests.e2e.mapped.conftest import ROBOT

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("mapped")]  # one worker holds the mapped stack
PLANS_SUCCEEDED = re.compile(r'liftnav_plan_seconds_count\{outcome="succeeded",planner="fast"\} ([0-9.]+)')


def plans_succeeded(client) -> float:
    found = PLANS_SUCCEEDED.search(client.get("/metrics").text)
    return 0.0 if found is None else float(found.group(1))


def test_fleet_api_and_live_events(mapped):
    stack = mapped.stack
    with stack.client(timeout=30.0) as client:
        planned_before = plans_succeeded(client)
        services = client.get("/v1/services").json()
        names = {s["name"] for s in services if s["alive"]}
        assert names == {"mapper", "detector", "lifter", "planner", "navigator", "gateway", "splatter"}  # conftest
        mapper = next(s for s in services if s["name"] == "mapper")
        assert mapper["robot_id"] == ROBOT and mapper["device"] == "CPU" and mapper["version"]
        assert mapper["received"] > 0 and mapper["pid"] > 0

        robot = client.get(f"/v1/robots/{ROBOT}").json()
        assert robot["map_version"] > 0 and robot["object_count"] >= 5
        assert robot["map_age_s"] < time.time() - mapped.played_at_s + 30  # updated at the stream's end
        assert set(robot["services_alive"]) == names
        assert [r["robot_id"] for r in client.get("/v1/robots").json()] == [ROBOT]
        assert client.get("/v1/robots/robot9").status_code == 404

        info = client.get(f"/v1/robots/{ROBOT}/map").json()
        png = client.get(f"/v1/robots/{ROBOT}/map.png", params={"z_m": 1.0, "pixels_per_cell": 2})
        assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.headers["x-map-version"] == str(info["map_version"]) or int(png.headers["x-map-version"]) >= 1
        outside = client.get(f"/v1/robots/{ROBOT}/map.png", params={"z_m": 50.0})
        assert outside.status_code == 422 and "outside the map" in outside.json()["detail"]

        goal = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"}).json()
        assert goal["status"] == "handed_over"
        trajectories = {t["goal_id"]: t for t in client.get(f"/v1/robots/{ROBOT}/trajectories").json()}
        assert len(trajectories[goal["goal_id"]]["trajectory"]["points"]) > 2
        canceled = client.post(f"/v1/robots/{ROBOT}/goals/{goal['goal_id']}/cancel")
        assert canceled.status_code == 200 and canceled.json()["status"] == "canceled"
        again = client.post(f"/v1/robots/{ROBOT}/goals/{goal['goal_id']}/cancel")
        assert again.status_code == 409 and "already canceled" in again.json()["detail"]

        metrics = client.get("/metrics").text
        assert (
            'liftnav_gateway_requests_total{method="POST",route="/v1/robots/{robot_id}/goals",status="201"}' in metrics
        )
        assert plans_succeeded(client) == planned_before + 1
        assert "liftnav_gateway_bus_received_total" in metrics
        assert "liftnav_service_messages_dropped_total{instance=" in metrics
    stack.check_alive()
    deadline = time.monotonic() + 10
    while not any(
        k == "goal" and d["goal_id"] == goal["goal_id"] and d["status"] == "canceled" for k, d in mapped.events
    ):
        assert time.monotonic() < deadline, "the goal's cancel never reached the event stream"
        time.sleep(0.05)
    kinds = {kind for kind, _ in mapped.events}
    assert {"pose", "map", "objects", "goal"} <= kinds, kinds
    goal_events = [d for kind, d in mapped.events if kind == "goal" and d["goal_id"] == goal["goal_id"]]
    statuses = [data["status"] for data in goal_events]
    assert statuses[-3:] == ["planning", "handed_over", "canceled"], statuses
