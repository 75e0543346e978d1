"""The gateway hands a robot only a trajectory the planner verified against its map: a real
gateway process, and on this side of the bus a planner that answers with a trajectory which
does not keep the robot radius (as the `paper` profile can), then with a verified one."""

import time

import numpy as np
import pytest

from liftnav import keys
from liftnav.messages import ArrayBlob, PlanReply, PlanRequest, RobotPose, Trajectory
from tests.stack_fixture import Collector, running_stack

pytestmark = pytest.mark.integration
ROBOT = "robotu"


def reply_for(request: PlanRequest, *, clearance_m: float) -> PlanReply:
    points = np.linspace(request.start_world_m, request.goal_world_m, 20)
    return PlanReply(
        request_id=request.request_id,
        ok=True,
        planner="paper",
        message="degree-8 B-spline optimised from the A* seed (paper profile)",
        goal_world_m=request.goal_world_m,
        points_world_m=ArrayBlob.from_array(points),
        times_s=ArrayBlob.from_array(np.linspace(0.0, 3.0, 20)),
        min_clearance_m=clearance_m,
        verified=clearance_m >= 0.1,
    )


def test_an_unverified_trajectory_never_reaches_a_client_as_succeeded(tmp_path):
    clearances = iter([0.004, 0.16])  # first through a wall's margin, then a safe one
    with running_stack(tmp_path, ("gateway",)) as stack:
        session = stack.session

        def answer(query):
            request = PlanRequest.decode(query.payload.to_bytes())
            query.reply(keys.plan(ROBOT), reply_for(request, clearance_m=next(clearances)).encode())
            query.drop()

        planner = session.declare_queryable(keys.plan(ROBOT), answer)
        published = Collector()
        trajectories = session.declare_subscriber(
            keys.trajectory(ROBOT), lambda s: published(None, Trajectory.decode(s.payload.to_bytes()))
        )
        pose = RobotPose(robot_id=ROBOT, stamp_ns=time.time_ns(), world_from_base=np.eye(4).tolist())
        with stack.client(timeout=20.0) as client:
            deadline = time.monotonic() + 30
            while client.get(f"/v1/robots/{ROBOT}").status_code == 404 and time.monotonic() < deadline:
                session.put(keys.pose(ROBOT), pose.encode())
                time.sleep(0.1)
            alive = client.get("/healthz").json()["services_alive"]
            assert alive.count("gateway") == 1, alive  # once per instance, however many replies carry it
            unsafe = client.post(f"/v1/robots/{ROBOT}/goals", json={"position": [2.0, 0.0, 0.0]})
            assert unsafe.status_code == 201, unsafe.text
            goal = unsafe.json()
            assert (goal["status"], goal["reason"], goal["nav2_error_code"]) == ("failed", "unsafe_trajectory", 208)
            assert goal["verified"] is False and goal["min_clearance_m"] == pytest.approx(0.004)
            assert goal["trajectory"] is None and "closer than the robot radius" in goal["message"]
            assert client.get(f"/v1/robots/{ROBOT}/goals/{goal['goal_id']}").json()["status"] == "failed"

            safe = client.post(f"/v1/robots/{ROBOT}/goals", json={"position": [2.0, 0.0, 0.0]}).json()
            assert (safe["status"], safe["verified"], safe["nav2_error_code"]) == ("succeeded", True, 0)
            assert safe["min_clearance_m"] == pytest.approx(0.16) and safe["trajectory"] is not None
            records = client.get(f"/v1/robots/{ROBOT}/trajectories").json()
            assert [r["goal_id"] for r in records] == [safe["goal_id"]]
        assert [t.goal_id for t in published.wait_for(1, timeout_s=5.0)] == [safe["goal_id"]]
        trajectories.undeclare()
        planner.undeclare()
        stack.check_alive()
