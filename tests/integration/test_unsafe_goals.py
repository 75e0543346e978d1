"""A robot is handed only a trajectory the planner verified against its map: real gateway and
navigator processes, and on this side of the bus a planner that answers `unsafe_trajectory` (the
only path it found does not keep the robot radius, as the `paper` profile's can), then a reply
that claims ok for an unverified trajectory (refused as malformed: ok means verified), then a
verified one."""

import time

import numpy as np
import pytest

from liftnav import keys, wire
from liftnav.messages import ArrayBlob, PlanReply, PlanRequest, RobotPose, Trajectory
from tests.stack_fixture import Collector, running_stack

pytestmark = pytest.mark.integration
ROBOT = "robotu"


def verified(request: PlanRequest) -> PlanReply:
    points = np.linspace(request.start_world_m, request.goal_world_m, 20)
    return PlanReply(
        request_id=request.request_id,
        ok=True,
        planner="paper",
        message="degree-8 B-spline optimised from the A* seed (paper profile)",
        goal_world_m=request.goal_world_m,
        points_world_m=ArrayBlob.from_array(points),
        times_s=ArrayBlob.from_array(np.linspace(0.0, 3.0, 20)),
        min_clearance_m=0.16,
        verified=True,
    )


def unsafe(request: PlanRequest) -> bytes:
    return PlanReply(
        request_id=request.request_id,
        ok=False,
        reason="unsafe_trajectory",
        planner="paper",
        message="the only path found (paper) comes 0.004 m from a mapped surface, closer than the robot radius 0.1 m",
        min_clearance_m=0.004,
    ).encode()


def claims_ok_unverified(request: PlanRequest) -> bytes:
    """A reply no LiftNav planner makes (PlanReply refuses it): ok for a trajectory 4 mm from a wall."""
    body = verified(request).model_dump(mode="python") | {"verified": False, "min_clearance_m": 0.004}
    return wire.pack(PlanReply.SCHEMA, body)


def test_an_unverified_trajectory_never_reaches_the_robot(tmp_path):
    answers = iter([unsafe, claims_ok_unverified, lambda request: verified(request).encode()])
    with running_stack(tmp_path, ("navigator", "gateway")) as stack:
        session = stack.session

        def answer(query):
            request = PlanRequest.decode(query.payload.to_bytes())
            query.reply(keys.plan(ROBOT), next(answers)(request))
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
            refused = client.post(f"/v1/robots/{ROBOT}/goals", json={"position": [2.0, 0.0, 0.0]})
            assert refused.status_code == 201, refused.text
            goal = refused.json()
            assert (goal["status"], goal["reason"], goal["nav2_error_code"]) == ("failed", "unsafe_trajectory", 208)
            assert goal["verified"] is None and goal["min_clearance_m"] == pytest.approx(0.004)
            assert goal["trajectory"] is None and "closer than the robot radius" in goal["message"]
            assert client.get(f"/v1/robots/{ROBOT}/goals/{goal['goal_id']}").json()["status"] == "failed"

            malformed = client.post(f"/v1/robots/{ROBOT}/goals", json={"position": [2.0, 0.0, 0.0]})
            assert malformed.status_code == 503 and "malformed reply" in malformed.json()["detail"], malformed.text
            (_, record) = client.get(f"/v1/robots/{ROBOT}/goals").json()
            assert (record["status"], record["reason"], record["trajectory"]) == ("failed", "planner_unavailable", None)

            safe = client.post(f"/v1/robots/{ROBOT}/goals", json={"position": [2.0, 0.0, 0.0]}).json()
            assert (safe["status"], safe["verified"], safe["nav2_error_code"]) == ("handed_over", True, 0)
            assert safe["min_clearance_m"] == pytest.approx(0.16) and safe["trajectory"] is not None
            records = client.get(f"/v1/robots/{ROBOT}/trajectories").json()
            assert [r["goal_id"] for r in records] == [safe["goal_id"]]
        assert [t.goal_id for t in published.wait_for(1, timeout_s=5.0)] == [safe["goal_id"]]
        trajectories.undeclare()
        planner.undeclare()
        stack.check_alive()
