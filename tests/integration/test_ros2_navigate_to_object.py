"""A ROS 2 robot asks for "the tv" the ROS way: the NavigateToObject action the bridge serves over
rmw_zenoh, played by a client written independently of the bridge (tests/ros_action_client.py):
goals go through the gateway and the navigator as REST goals do (one list of goals, both ways),
bad requests are answered, counted and dropped, a cancel ends a goal canceled; the registry is a
latched vision_msgs/Detection3DArray. The flight itself (feedback while the simulated robot flies,
the result `arrived`) is the `flies` test at the end."""

import uuid

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from zenoh.ext import HistoryConfig, declare_advanced_subscriber

from liftnav_tools.datasets import open_dataset
from liftnav_tools.gateway_client import wait_until_lifted
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.stack import SERVICES, free_tcp_ports
from tests.ros_action_client import RosActionClient
from tests.stack_fixture import running_stack, statuses, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"
ACCEPTED, EXECUTING, CANCELING, SUCCEEDED, CANCELED, ABORTED = 1, 2, 3, 4, 5, 6
REST_GOALS = uuid.UUID("6c69667a-6e61-7600-8000-000000000000")  # the bridge's UUIDs of REST goals (its docs)
VISION_MSGS = {  # vision_msgs 4.x, as its .msg files say
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score",
    "vision_msgs/msg/ObjectHypothesisWithPose": "vision_msgs/ObjectHypothesis hypothesis\n"
    "geometry_msgs/PoseWithCovariance pose",
    "vision_msgs/msg/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size",
    "vision_msgs/msg/Detection3D": "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
    "vision_msgs/BoundingBox3D bbox\nstring id",
    "vision_msgs/msg/Detection3DArray": "std_msgs/Header header\nvision_msgs/Detection3D[] detections",
}


def vision_store():
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in VISION_MSGS.items():
        types |= get_types_from_msg(text, name)
    store.register(types)
    return store


def bridge_status(session) -> dict:
    return statuses(session).get("ros2bridge", {}).get("navigate_to_object") or {}


def test_a_ros2_action_client_is_answered_refused_and_canceled_and_shares_the_goals_with_rest(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    frames = [dataset[i] for i in range(0, len(dataset), 3)]
    port = free_tcp_ports(1)[0]
    with running_stack(
        tmp_path, (*SERVICES, "ros2bridge"), robot_id=ROBOT, http_port=port, service_env=world_service_env("demo")
    ) as stack:
        session = stack.session
        until(lambda: bridge_status(session), 20, "the bridge's action server")
        play(session, frames, robot_id=ROBOT, rate_hz=5.0, in_step_with_mapper=True, show_progress=False)
        ros = RosActionClient(session)
        try:
            with stack.client(timeout=30.0) as client:
                wait_until_lifted(client, "tv", timeout_s=30, robot_id=ROBOT)
                (tv,) = [o for o in client.get(f"/v1/robots/{ROBOT}/objects").json() if o["label"] == "tv"]

                # a request that does not decode, one that names nothing: answered, not accepted, counted
                assert not ros.send_goal_bytes(b"\x00\x01\x00\x00garbage").accepted
                assert not ros.send_goal()[1]
                assert bridge_status(session)["malformed"] == {"send_goal": 1}

                # an object the registry does not hold: accepted, then refused with REST's sentence
                missing, accepted = ros.send_goal(object_id=9999)
                assert accepted
                refused = ros.get_result(missing, timeout_s=30)
                assert refused.status == ABORTED and refused.result.outcome == "refused"
                assert refused.result.reason == "http_404" and "has no object 9999" in refused.result.message

                # "the tv": handed over (nothing flies here), the same goal in REST; canceled from ROS
                goal_uuid, accepted = ros.send_goal(query="the tv")
                assert accepted
                feedback = until(lambda: ros.feedback_of(goal_uuid), 30, "feedback on the tv goal")
                assert feedback[-1].label == "tv" and feedback[-1].object_id == tv["id"]
                assert feedback[-1].status == "handed_over" and feedback[-1].distance_remaining_m == -1.0
                np.testing.assert_allclose(
                    [feedback[-1].target.x, feedback[-1].target.y, feedback[-1].target.z], tv["centroid"], atol=1e-6
                )
                assert until(lambda: ros.status_of(goal_uuid) == EXECUTING, 10, "the goal executing in the status")
                (rest,) = [g for g in client.get(f"/v1/robots/{ROBOT}/goals").json() if g["query"] == "the tv"]
                assert rest["status"] == "handed_over"
                canceled = ros.cancel(goal_uuid)
                assert canceled.return_code == 0 and [bytes(g.goal_id.uuid) for g in canceled.goals_canceling] == [
                    goal_uuid
                ]
                result = ros.get_result(goal_uuid, timeout_s=30)
                assert result.status == CANCELED and result.result.outcome == "canceled"
                assert result.result.goal_id == rest["goal_id"] and result.result.label == "tv"
                end = result.result.goal_pose  # the Nav2 hand-off's pose (examples/ros2): where LiftNav's path ends
                assert end.header.frame_id == "map"
                np.testing.assert_allclose([end.pose.position.x, end.pose.position.y, end.pose.position.z],
                                           rest["goal_position"], atol=1e-6)  # fmt: skip
                assert client.get(f"/v1/robots/{ROBOT}/goals/{rest['goal_id']}").json()["status"] == "canceled"
                assert ros.cancel(goal_uuid).return_code == 3  # ERROR_GOAL_TERMINATED
                assert ros.get_result(uuid.uuid4().bytes, timeout_s=10).status == 0  # an unknown goal: UNKNOWN

                # a goal from REST shows to ROS, and a ROS cancel of it reaches the navigator
                couch = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the couch"})
                assert couch.status_code == 201, couch.text
                couch_uuid = uuid.uuid5(REST_GOALS, couch.json()["goal_id"]).bytes
                until(lambda: ros.status_of(couch_uuid) == EXECUTING, 10, "the REST goal in the action's status")
                assert ros.cancel(couch_uuid).return_code == 0
                until(
                    lambda: (
                        client.get(f"/v1/robots/{ROBOT}/goals/{couch.json()['goal_id']}").json()["status"] == "canceled"
                    ),
                    10,
                    "the REST goal canceled from ROS",
                )
                # each goal once: a ROS goal's records that came before the gateway's answer are not a REST goal
                until(lambda: ros.status_of(couch_uuid) == CANCELED, 10, "the REST goal canceled in the status")
                assert set(ros.statuses[-1]) == {missing, goal_uuid, couch_uuid}, ros.statuses[-1]

            # the registry, latched: a subscriber that comes after it was published gets it
            store, arrays = vision_store(), []
            key = "0/liftnav/objects3d/vision_msgs::msg::dds_::Detection3DArray_/*"
            late = declare_advanced_subscriber(
                session,
                key,
                lambda s: arrays.append(s.payload.to_bytes()),
                history=HistoryConfig(detect_late_publishers=True),
            )
            until(lambda: arrays, 10, "the latched Detection3DArray")
            late.undeclare()
            tokens = [str(r.ok.key_expr) for r in session.liveliness().get("@ros2_lv/0/**", timeout=2) if r.ok]
        finally:
            ros.close()
    action = "%liftnav%navigate_to_object%_action%"  # `ros2 action list` sees the action: its servers and topics
    for kind, part, dds_type in [("SS", "send_goal", "liftnav_interfaces::action::dds_::NavigateToObject_SendGoal_"),
                                 ("SS", "cancel_goal", "action_msgs::srv::dds_::CancelGoal_"),
                                 ("SS", "get_result", "liftnav_interfaces::action::dds_::NavigateToObject_GetResult_"),
                                 ("MP", "feedback", "NavigateToObject_FeedbackMessage_"),
                                 ("MP", "status", "action_msgs::msg::dds_::GoalStatusArray_/")]:  # fmt: skip
        assert any(f"/{kind}/" in t and f"{action}{part}/" in t and dds_type in t for t in tokens), (part, tokens)
    assert any("%liftnav%objects3d/vision_msgs::msg::dds_::Detection3DArray_/" in t and t.endswith("/:1:,1:,:,:,,")
               for t in tokens)  # fmt: skip
    objects = store.deserialize_cdr(arrays[-1], "vision_msgs/msg/Detection3DArray")
    assert objects.header.frame_id == "map"
    by_id = {int(d.id): d for d in objects.detections}
    assert by_id[tv["id"]].results[0].hypothesis.class_id == "tv"
    centre = by_id[tv["id"]].bbox.center.position
    np.testing.assert_allclose(
        [centre.x, centre.y, centre.z], (np.array(tv["aabb_min"]) + tv["aabb_max"]) / 2, atol=1e-6
    )


@pytest.mark.flies
def test_a_ros2_action_goal_flies_the_simulated_robot_to_the_tv_with_feedback_and_a_cancel_stops_it(tmp_path):
    """`liftnav sim robot` (its own process) looks around, its map and registry grow; a ROS client
    sends "the tv": feedback while it flies, the distance left falling, then the result `arrived`
    with the goal pose Nav2 can take; a second goal canceled from ROS mid-way ends canceled."""
    import subprocess
    import sys
    import time

    port = free_tcp_ports(1)[0]
    with running_stack(tmp_path, (*SERVICES, "ros2bridge"), robot_id=ROBOT, http_port=port,
                       service_env=world_service_env("demo")) as stack:  # fmt: skip
        robot = subprocess.Popen(
            [sys.executable, "-m", "liftnav_tools.cli", "sim", "robot", "--world", "demo", "--robot", ROBOT,
             "--connect", stack.endpoint("control")],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        ros = RosActionClient(stack.session)
        try:
            with stack.client(timeout=30.0) as client:

                def pose():
                    response = client.get(f"/v1/robots/{ROBOT}")
                    return response.json() if response.status_code == 200 else None

                start = until(pose, 120, "the simulated robot's pose")
                wait_until_lifted(client, "tv", timeout_s=120, robot_id=ROBOT)  # seen while it looks around
                risen = until(lambda: (p := pose())["position"][2] > start["position"][2] + 0.29 and p, 60,
                              "the look-around's rise", poll_s=0.2)  # fmt: skip
                until(lambda: (pose()["map_frames_through_stamp_ns"] or 0) >= risen["pose_stamp_ns"], 60,
                      "the map after the rise")  # fmt: skip

                goal_uuid, accepted = ros.send_goal(query="the tv")
                assert accepted
                result = ros.get_result(goal_uuid, timeout_s=120)
                assert result.status == SUCCEEDED and result.result.outcome == "arrived", result.result.message
                record = client.get(f"/v1/robots/{ROBOT}/goals/{result.result.goal_id}").json()
                assert record["status"] == "arrived" and result.result.label == "tv"
                end = result.result.goal_pose.pose.position
                np.testing.assert_allclose([end.x, end.y, end.z], record["goal_position"], atol=1e-6)
                distances = [f.distance_remaining_m for f in ros.feedback_of(goal_uuid) if f.status == "executing"]
                assert len(distances) >= 3 and distances[0] > distances[-1] + 0.3, distances
                assert sum(b > a + 1e-6 for a, b in zip(distances, distances[1:])) <= len(distances) // 10  # falling
                assert ros.status_of(goal_uuid) == SUCCEEDED

                back, accepted = ros.send_goal(position=start["position"])
                assert accepted
                until(lambda: [f for f in ros.feedback_of(back) if f.status == "executing"], 30, "the way back flown")
                canceled = ros.cancel(back)
                assert canceled.return_code == 0
                result = ros.get_result(back, timeout_s=30)
                assert result.status == CANCELED and result.result.outcome == "canceled"
                time.sleep(2.0)  # braking from at most 1 m/s at 1 m/s² takes 1 s
                rest = np.array(pose()["position"])
                assert np.linalg.norm(rest - start["position"]) > 0.2  # short of the canceled goal
        finally:
            ros.close()
            robot.terminate()
            print(f"----- sim robot -----\n{robot.communicate(timeout=30)[0][-3000:]}")


def test_the_action_in_ros2dds_mode_answers_on_the_plain_names_without_attachments(tmp_path):
    """A DDS robot behind zenoh-bridge-ros2dds: the action's services on `<action>/_action/<part>`,
    plain CDR both ways. No robot has a pose yet: a goal is accepted and ends refused with REST's
    sentence; a request that does not decode is answered and counted."""
    port = free_tcp_ports(1)[0]
    env = {"ros2bridge": {"ROS2BRIDGE_MODE": "ros2dds"}}
    with running_stack(tmp_path, ("navigator", "gateway", "ros2bridge"), robot_id=ROBOT, http_port=port,
                       service_env=env) as stack:  # fmt: skip
        until(lambda: bridge_status(stack.session), 20, "the bridge's action server")
        ros = RosActionClient(stack.session, mode="ros2dds")
        try:
            assert not ros.send_goal_bytes(b"\x00\x01\x00\x00garbage").accepted
            goal_uuid, accepted = ros.send_goal(query="the tv")
            assert accepted
            result = ros.get_result(goal_uuid, timeout_s=30)
            until(lambda: ros.status_of(goal_uuid) == ABORTED, 10, "the refused goal in the status")
            status = bridge_status(stack.session)
        finally:
            ros.close()
    assert result.status == ABORTED and result.result.outcome == "refused" and result.result.reason == "http_404"
    assert "is unknown: it has published no pose" in result.result.message
    assert status["malformed"] == {"send_goal": 1} and status["received"] == {"send_goal": 1, "get_result": 1}
