"""The gateway's fleet API on the whole stack: robot status, services, the map as PNG,
trajectories, cancel, Prometheus metrics and the live event stream."""

import threading
import time

import pytest

from liftnav.datasets import open_dataset
from liftnav.gateway_client import follow_events, wait_until_lifted
from liftnav.play import play
from liftnav.sim.cache import world_service_env
from liftnav.stack import SERVICES, free_tcp_ports
from tests.stack_fixture import running_stack

pytestmark = pytest.mark.e2e
ROBOT = "robot1"


def test_fleet_api_and_live_events(tmp_path, demo_dataset):
    port = free_tcp_ports(1)[0]
    with running_stack(
        tmp_path, SERVICES, robot_id=ROBOT, http_port=port, service_env=world_service_env("demo")
    ) as stack:
        events, stop = [], threading.Event()
        reader = threading.Thread(
            target=follow_events,
            args=(stack.base_url, lambda kind, data: events.append((kind, data)), stop),
            kwargs={"token": stack.read_token},
            daemon=True,
        )
        reader.start()
        play(
            stack.session,
            open_dataset(demo_dataset),
            robot_id=ROBOT,
            rate_hz=10.0,
            in_step_with_mapper=True,
            show_progress=False,
        )
        with stack.client(timeout=30.0) as client:
            wait_until_lifted(client, "tv", timeout_s=30, robot_id=ROBOT)
            services = client.get("/v1/services").json()
            names = {s["name"] for s in services if s["alive"]}
            assert names == {"mapper", "detector", "lifter", "planner", "gateway"}
            mapper = next(s for s in services if s["name"] == "mapper")
            assert mapper["robot_id"] == ROBOT and mapper["device"] == "CPU" and mapper["version"]
            assert mapper["received"] > 0 and mapper["pid"] > 0

            robot = client.get(f"/v1/robots/{ROBOT}").json()
            assert robot["map_version"] > 0 and robot["object_count"] >= 5 and robot["map_age_s"] < 30
            assert set(robot["services_alive"]) == {"mapper", "detector", "lifter", "planner", "gateway"}
            assert [r["robot_id"] for r in client.get("/v1/robots").json()] == [ROBOT]
            assert client.get("/v1/robots/robot9").status_code == 404

            info = client.get(f"/v1/robots/{ROBOT}/map").json()
            png = client.get(f"/v1/robots/{ROBOT}/map.png", params={"z_m": 1.0, "pixels_per_cell": 2})
            assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
            assert png.headers["x-map-version"] == str(info["map_version"]) or int(png.headers["x-map-version"]) >= 1
            outside = client.get(f"/v1/robots/{ROBOT}/map.png", params={"z_m": 50.0})
            assert outside.status_code == 422 and "outside the map" in outside.json()["detail"]

            goal = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"}).json()
            assert goal["status"] == "succeeded"
            trajectories = client.get(f"/v1/robots/{ROBOT}/trajectories").json()
            assert trajectories[0]["goal_id"] == goal["goal_id"] and len(trajectories[0]["trajectory"]["points"]) > 2
            canceled = client.post(f"/v1/robots/{ROBOT}/goals/{goal['goal_id']}/cancel")
            assert canceled.status_code == 200 and canceled.json()["status"] == "canceled"
            again = client.post(f"/v1/robots/{ROBOT}/goals/{goal['goal_id']}/cancel")
            assert again.status_code == 409 and "already canceled" in again.json()["detail"]

            metrics = client.get("/metrics").text
            assert (
                'liftnav_gateway_requests_total{method="POST",route="/v1/robots/{robot_id}/goals",status="201"}'
                in metrics
            )
            assert 'liftnav_plan_seconds_count{outcome="succeeded",planner="fast"} 1.0' in metrics
            assert "liftnav_gateway_bus_received_total" in metrics
            assert "liftnav_service_messages_dropped_total{instance=" in metrics
            time.sleep(0.5)
        stop.set()
        stack.check_alive()
    kinds = {kind for kind, _ in events}
    assert {"pose", "map", "objects", "goal"} <= kinds, kinds
    statuses = [data["status"] for kind, data in events if kind == "goal" and data["goal_id"] == goal["goal_id"]]
    assert statuses[-3:] == ["planning", "succeeded", "canceled"], statuses
