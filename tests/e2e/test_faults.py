"""Faults under supervision, as `liftnav up` runs the stack: each service SIGKILLed in turn is
restarted by the supervisor (with back-off, reported on /v1/services) and comes back with its
state — the lifter's registry, the mapper's map from its snapshot, the navigator's goal records —
while a dead planner costs a clean 503 within 2 s, not a hung request.

Its own stacks: each kills services, which would take a shared stack down with it."""

import json
import os
import signal
import threading
import time

import numpy as np
import pytest

from liftnav import keys
from liftnav.messages import RobotPose
from liftnav.supervision import RestartPolicy
from liftnav_tools.datasets import open_dataset
from liftnav_tools.gateway_client import wait_for_label
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.stack import SERVICES, free_tcp_ports
from tests.stack_fixture import running_stack, statuses, until

pytestmark = pytest.mark.e2e
ROBOT = "robot1"
BACKOFF_S = 2.0  # long enough to see the back-off on /v1/services
GOAL = {"query": "go to the tv"}


def kill(stack, name: str) -> int:
    pid = stack.processes[name].pid
    os.killpg(pid, signal.SIGKILL)
    return pid


def planner_has_the_mappers_map(stack) -> bool:
    held = statuses(stack.session)
    return held["planner"]["maps"].get(ROBOT) == held["mapper"]["map_version"]


def service_row(client, name: str) -> dict:
    rows = [s for s in client.get("/v1/services").json() if s["name"] == name]
    return max(rows, key=lambda s: (s["alive"], s["pid"]))


def mapper_status(stack) -> dict:
    pid = stack.processes["mapper"].pid
    for reply in stack.session.get(keys.status("mapper", "*"), timeout=3.0):
        if reply.ok is not None and json.loads(reply.ok.payload.to_bytes())["pid"] == pid:
            return json.loads(reply.ok.payload.to_bytes())
    raise AssertionError("the mapper answered no status")


@pytest.mark.parametrize("topology", ["mesh", "router"])
def test_killed_services_come_back_with_their_state(tmp_path, demo_dataset, topology):
    port = free_tcp_ports(1)[0]
    with running_stack(
        tmp_path,
        SERVICES,
        robot_id=ROBOT,
        http_port=port,
        service_env=world_service_env("demo"),
        topology=topology,
        state_dir=tmp_path / "state",
        supervise=True,
        restart_policy=RestartPolicy(initial_backoff_s=BACKOFF_S),
    ) as stack:
        client = stack.client(timeout=30.0)
        stop_playing, dataset = threading.Event(), open_dataset(demo_dataset)
        player = threading.Thread(
            target=play,
            args=(stack.session, dataset),
            # up to twice round, stopped once the tv is lifted and the room mapped once round: the
            # stream goes on after the lifter's restart, however long the first objects took to
            # lift on a loaded machine (once round, the tv was seen before it was back)
            kwargs={"robot_id": ROBOT, "rate_hz": 8.0, "loops": 2, "stop": stop_playing, "show_progress": False},
        )
        player.start()

        # The lifter, mid-stream: every instance it had committed is there after the restart.
        held = until(lambda: len(client.get(f"/v1/robots/{ROBOT}/objects").json()) >= 3, 60, "3 objects lifted")
        held = {o["id"]: o["label"] for o in client.get(f"/v1/robots/{ROBOT}/objects").json()}
        assert player.is_alive(), "the stream ended before the lifter was killed"
        old_pid = kill(stack, "lifter")
        backing_off = until(lambda: service_row(client, "lifter")["state"] == "backing_off", 5, "lifter backing off")
        row = service_row(client, "lifter")
        assert backing_off and not row["alive"] and row["last_exit_code"] == -signal.SIGKILL
        assert 0 < row["restart_in_s"] <= BACKOFF_S
        stack.wait_restarted("lifter", old_pid)
        after = {o["id"]: o["label"] for o in client.get(f"/v1/robots/{ROBOT}/objects").json()}
        assert held.items() <= after.items(), f"lost {set(held.items()) - set(after.items())}"
        wait_for_label(client, "tv", timeout_s=60, robot_id=ROBOT)  # held from before, or seen since
        # the goals below plan on the map of a whole loop: on a part of one, the planner's A* seed
        # fallback can come within the robot radius of the map (refused: unsafe_trajectory)
        until(lambda: (s := mapper_status(stack))["frames_integrated"] + s["frames_coalesced"] >= len(dataset), 60,
              "the room mapped once round")  # fmt: skip
        stop_playing.set()
        player.join()
        until(lambda: planner_has_the_mappers_map(stack), 10, "the planner holding the mapper's last map version")
        first = client.post(f"/v1/robots/{ROBOT}/goals", json=GOAL)
        assert first.status_code == 201 and first.json()["status"] == "handed_over", first.text

        # The planner: a clean 503 at once, success again once it is back, the same gateway.
        gateway_pid = stack.processes["gateway"].pid
        kill(stack, "planner")
        started = time.monotonic()
        refused = client.post(f"/v1/robots/{ROBOT}/goals", json=GOAL)
        refused_s = time.monotonic() - started
        assert refused.status_code == 503 and "planner" in refused.json()["detail"], refused.text
        assert refused_s < 2.0, f"503 after {refused_s:.2f} s"
        back = until(
            lambda: (r := client.post(f"/v1/robots/{ROBOT}/goals", json=GOAL)).status_code == 201 and r, 60, "planning"
        )
        assert back.json()["status"] == "handed_over" and stack.processes["gateway"].pid == gateway_pid
        back_s = time.monotonic() - started
        print(f"planner killed: 503 after {refused_s * 1000:.0f} ms, planning again after {back_s:.1f} s")

        # The mapper: resumes from the snapshot it saved on request, frames and map version kept.
        saved = client.post(f"/v1/robots/{ROBOT}/map/snapshot")
        assert saved.status_code == 200 and "snapshot-" in saved.json()["path"], saved.text
        before = mapper_status(stack)
        stack.wait_restarted("mapper", kill(stack, "mapper"))
        resumed = mapper_status(stack)
        assert resumed["frames_integrated"] == before["frames_integrated"] > 0
        assert resumed["map_version"] >= before["map_version"] > 0

        # The gateway keeps no goals: a new process serves the navigator's records as they were.
        recorded = client.get(f"/v1/robots/{ROBOT}/goals").json()
        stack.wait_restarted("gateway", kill(stack, "gateway"))
        until(lambda: client.get("/healthz").status_code == 200, 10, "the gateway serving")
        assert client.get(f"/v1/robots/{ROBOT}/goals").json() == recorded
        goal_id = first.json()["goal_id"]
        assert client.get(f"/v1/robots/{ROBOT}/goals/{goal_id}").json()["status"] == "canceled"  # replaced by back

        # The navigator: its new process reads the records back; the goal it had handed over (no
        # robot flies it here) is failed, since nothing watched it meanwhile.
        stack.wait_restarted("navigator", kill(stack, "navigator"))
        reread = until(lambda: (r := client.get(f"/v1/robots/{ROBOT}/goals")).status_code == 200 and r.json(), 10,
                       "the navigator answering")  # fmt: skip
        interrupted = back.json()["goal_id"]
        others = [g for g in recorded if g["goal_id"] != interrupted]
        assert [g for g in reread if g["goal_id"] != interrupted] == others
        (after,) = [g for g in reread if g["goal_id"] == interrupted]
        assert (after["status"], after["reason"]) == ("failed", "navigator_restarted"), after

        names = ("lifter", "planner", "mapper", "gateway", "navigator")
        restarts = {name: service_row(client, name)["restarts"] for name in names}
        assert restarts == {"lifter": 1, "planner": 1, "mapper": 1, "gateway": 1, "navigator": 1}
        assert service_row(client, "detector")["restarts"] == 0
        client.close()


def test_a_frozen_lifter_or_planner_costs_a_clean_504_that_says_it_did_not_answer(tmp_path):
    """Zenoh answers a query nobody answered in time with an error reply of its own ("Timeout"):
    it is a 504 naming the wait, never a 500 or a 400 with that word; a goal whose plan outlived
    its budget is recorded failed with reason timeout (Nav2's TIMEOUT)."""
    env = {"gateway": {"GATEWAY_PLAN_TIMEOUT_S": "2"}, "navigator": {"NAVIGATOR_PLAN_TIMEOUT_S": "2"}}
    with running_stack(tmp_path, ("lifter", "planner", "navigator", "gateway"), robot_id=ROBOT,
                       http_port=free_tcp_ports(1)[0],
                       service_env=env) as stack:  # fmt: skip
        client = stack.client(timeout=30.0)
        pose = RobotPose(robot_id=ROBOT, stamp_ns=time.time_ns(), world_from_base=np.eye(4).tolist())
        stack.session.put(keys.pose(ROBOT), pose.encode())  # the robot is known to the gateway
        until(lambda: client.get(f"/v1/robots/{ROBOT}/objects").status_code == 200, 10, "the registry answered")
        for frozen, requests in (
            ("lifter", [("post", f"/v1/robots/{ROBOT}/goals", GOAL), ("get", f"/v1/robots/{ROBOT}/objects", None)]),
            ("planner", [("post", f"/v1/robots/{ROBOT}/goals", {"position": [1.0, 0.0, 0.0]})]),
        ):
            pid = stack.processes[frozen].pid
            os.killpg(pid, signal.SIGSTOP)  # alive on the bus, answering nothing
            try:
                for method, path, body in requests:
                    response = client.request(method, path, json=body)
                    assert response.status_code == 504, response.text
                    assert f"the {frozen}" in response.json()["detail"] and "did not answer within" in response.text
            finally:
                os.killpg(pid, signal.SIGCONT)
        records = client.get(f"/v1/robots/{ROBOT}/goals").json()
        timed_out = [r for r in records if r["reason"] == "timeout"]
        assert len(timed_out) == 1 and timed_out[0]["status"] == "failed" and timed_out[0]["nav2_error_code"] == 207
        assert client.get(f"/v1/robots/{ROBOT}/objects").status_code == 200
        stack.check_alive()
