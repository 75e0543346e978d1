"""A ROS 2 action client on Zenoh as rmw_zenoh makes one, written from its design and source and
independently of the bridge's encoder: the action's types parsed here from its .action file by
rosbags (each service's request and response as rosidl names them), rosbags' CDR, keys
`<domain>/<action>/_action/<part>/<DDS type>/<RIHS01>`, queries with the 33-byte attachment
(sequence number, time, the client's GID) and replies that carry the request's sequence number and
the client's GID back. The hashes are rosidl's algorithm (liftnav/ros/interfaces.rihs01, checked
against hashes rosidl generated in tests/unit/test_ros_interfaces.py)."""

import os
import struct
import threading
import time
import uuid as uuidlib

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from liftnav.ros.interfaces import NAVIGATE_TO_OBJECT_FILE, rihs01

ACTION = "liftnav_interfaces/action/NavigateToObject"


def action_store():
    """The action's types as rosidl makes them, from the .action file (plus action_msgs' CancelGoal)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    goal, result, feedback = NAVIGATE_TO_OBJECT_FILE.read_text().split("\n---\n")
    texts = {
        f"{ACTION}_Goal": goal,
        f"{ACTION}_Result": result,
        f"{ACTION}_Feedback": feedback,
        f"{ACTION}_SendGoal_Request": f"unique_identifier_msgs/UUID goal_id\n{ACTION}_Goal goal",
        f"{ACTION}_SendGoal_Response": "bool accepted\nbuiltin_interfaces/Time stamp",
        f"{ACTION}_SendGoal_Event": "service_msgs/ServiceEventInfo info\n"
        f"{ACTION}_SendGoal_Request[<=1] request\n{ACTION}_SendGoal_Response[<=1] response",
        f"{ACTION}_SendGoal": f"{ACTION}_SendGoal_Request request_message\n"
        f"{ACTION}_SendGoal_Response response_message\n{ACTION}_SendGoal_Event event_message",
        f"{ACTION}_GetResult_Request": "unique_identifier_msgs/UUID goal_id",
        f"{ACTION}_GetResult_Response": f"int8 status\n{ACTION}_Result result",
        f"{ACTION}_GetResult_Event": "service_msgs/ServiceEventInfo info\n"
        f"{ACTION}_GetResult_Request[<=1] request\n{ACTION}_GetResult_Response[<=1] response",
        f"{ACTION}_GetResult": f"{ACTION}_GetResult_Request request_message\n"
        f"{ACTION}_GetResult_Response response_message\n{ACTION}_GetResult_Event event_message",
        f"{ACTION}_FeedbackMessage": f"unique_identifier_msgs/UUID goal_id\n{ACTION}_Feedback feedback",
        "action_msgs/srv/CancelGoal_Request": "action_msgs/GoalInfo goal_info",
        "action_msgs/srv/CancelGoal_Response": "int8 return_code\naction_msgs/GoalInfo[] goals_canceling",
        "action_msgs/srv/CancelGoal_Event": "service_msgs/ServiceEventInfo info\n"
        "action_msgs/srv/CancelGoal_Request[<=1] request\naction_msgs/srv/CancelGoal_Response[<=1] response",
        "action_msgs/srv/CancelGoal": "action_msgs/srv/CancelGoal_Request request_message\n"
        "action_msgs/srv/CancelGoal_Response response_message\naction_msgs/srv/CancelGoal_Event event_message",
    }
    types = {}
    for name, text in texts.items():
        types |= get_types_from_msg(text, name)
    store.register(_srv_names(types))
    return store


def _srv_names(value):
    """rosbags' .msg parser files `pkg/srv/Name` types as `pkg/srv/msg/Name`: rosidl's names back."""
    if isinstance(value, str):
        return value.replace("/srv/msg/", "/srv/")
    if isinstance(value, dict):
        return {_srv_names(k): _srv_names(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_srv_names(v) for v in value)
    return value


class RosActionClient:
    def __init__(
        self, session: zenoh.Session, action_name: str = "/liftnav/navigate_to_object", mode: str = "rmw_zenoh"
    ) -> None:
        """mode: rmw_zenoh, or ros2dds (a DDS robot behind zenoh-bridge-ros2dds: keys are the names,
        no attachments)."""
        self.session, self.name, self.mode = session, action_name.strip("/"), mode
        self.store = action_store()
        self.T = self.store.types
        self.gid, self.sequence = os.urandom(16), 0
        self.feedback: list = []
        self.statuses: list = []
        self._lock = threading.Lock()
        self._entities = [
            session.declare_subscriber(self.key("feedback", f"{ACTION}_FeedbackMessage"), self._on_feedback),
        ]
        from zenoh.ext import HistoryConfig, declare_advanced_subscriber

        self._entities.append(
            declare_advanced_subscriber(  # the status is TRANSIENT_LOCAL
                session,
                self.key("status", "action_msgs/msg/GoalStatusArray"),
                self._on_status,
                history=HistoryConfig(detect_late_publishers=True),
            )
        )

    def close(self) -> None:
        for entity in self._entities:
            entity.undeclare()

    def key(self, part: str, typename: str) -> str:
        if self.mode == "ros2dds":
            return f"{self.name}/_action/{part}"
        package, kind, name = typename.split("/")
        return f"0/{self.name}/_action/{part}/{package}::{kind}::dds_::{name}_/{rihs01(self.store, typename)}"

    def _on_feedback(self, sample) -> None:
        message = self.store.deserialize_cdr(sample.payload.to_bytes(), f"{ACTION}_FeedbackMessage")
        with self._lock:
            self.feedback.append((bytes(message.goal_id.uuid), message.feedback))

    def _on_status(self, sample) -> None:
        message = self.store.deserialize_cdr(sample.payload.to_bytes(), "action_msgs/msg/GoalStatusArray")
        with self._lock:
            self.statuses.append({bytes(s.goal_info.goal_id.uuid): s.status for s in message.status_list})

    def call(self, part: str, service: str, payload: bytes, timeout_s: float):
        """The response payload of one request, its reply checked as rmw_zenoh's client does."""
        self.sequence += 1
        attachment = struct.pack("<qqB", self.sequence, time.time_ns(), 16) + self.gid
        if self.mode == "ros2dds":
            attachment = None
        replies = list(
            self.session.get(self.key(part, service), payload=payload, attachment=attachment, timeout=timeout_s)
        )
        ok = [r.ok for r in replies if r.ok is not None]
        assert ok, f"no reply to {part}: {[r.err.payload.to_string() for r in replies if r.err is not None]}"
        if self.mode == "ros2dds":
            assert ok[0].attachment is None
            return ok[0].payload.to_bytes()
        reply_attachment = ok[0].attachment.to_bytes()
        sequence, _, length = struct.unpack("<qqB", reply_attachment[:17])
        assert (sequence, length, reply_attachment[17:]) == (self.sequence, 16, self.gid), "not our reply"
        return ok[0].payload.to_bytes()

    def uuid(self, goal_uuid: bytes):
        return self.T["unique_identifier_msgs/msg/UUID"](uuid=np.frombuffer(goal_uuid, np.uint8).copy())

    def send_goal(self, *, query: str = "", object_id: int = -1, position=None, goal_mode: str = "approach"):
        """(goal UUID, accepted)."""
        goal_uuid = uuidlib.uuid4().bytes
        point = self.T["geometry_msgs/msg/Point"](*(position if position is not None else (0.0, 0.0, 0.0)))
        goal = self.T[f"{ACTION}_Goal"](
            query=query, object_id=object_id, use_position=position is not None, position=point, goal_mode=goal_mode
        )
        request = self.T[f"{ACTION}_SendGoal_Request"](goal_id=self.uuid(goal_uuid), goal=goal)
        payload = bytes(self.store.serialize_cdr(request, f"{ACTION}_SendGoal_Request"))
        return goal_uuid, self.send_goal_bytes(payload).accepted

    def send_goal_bytes(self, payload: bytes, timeout_s: float = 10.0):
        answer = self.call("send_goal", f"{ACTION}_SendGoal", payload, timeout_s)
        return self.store.deserialize_cdr(answer, f"{ACTION}_SendGoal_Response")

    def get_result(self, goal_uuid: bytes, timeout_s: float):
        request = self.T[f"{ACTION}_GetResult_Request"](goal_id=self.uuid(goal_uuid))
        payload = bytes(self.store.serialize_cdr(request, f"{ACTION}_GetResult_Request"))
        answer = self.call("get_result", f"{ACTION}_GetResult", payload, timeout_s)
        return self.store.deserialize_cdr(answer, f"{ACTION}_GetResult_Response")

    def cancel(self, goal_uuid: bytes):
        stamp = self.T["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
        info = self.T["action_msgs/msg/GoalInfo"](goal_id=self.uuid(goal_uuid), stamp=stamp)
        request = self.T["action_msgs/srv/CancelGoal_Request"](goal_info=info)
        payload = bytes(self.store.serialize_cdr(request, "action_msgs/srv/CancelGoal_Request"))
        answer = self.call("cancel_goal", "action_msgs/srv/CancelGoal", payload, 10.0)
        return self.store.deserialize_cdr(answer, "action_msgs/srv/CancelGoal_Response")

    def feedback_of(self, goal_uuid: bytes) -> list:
        with self._lock:
            return [f for u, f in self.feedback if u == goal_uuid]

    def status_of(self, goal_uuid: bytes) -> int | None:
        with self._lock:
            for statuses in reversed(self.statuses):
                if goal_uuid in statuses:
                    return statuses[goal_uuid]
        return None
