"""The NavigateToObject action (ros/liftnav_interfaces) served to ROS 2 as rmw_zenoh puts an action
on Zenoh: three services (queryables) and two topics under `<action>/_action/`:
- `send_goal` (NavigateToObject_SendGoal): the goal is asked of the gateway on the bus
  (`<robot>/goals/ask`), which resolves it as REST's POST goals does and hands it to the navigator;
  accepted at once, it fails (ABORTED, outcome `refused`, with REST's status and sentence) when the
  gateway cannot plan it;
- `cancel_goal` (action_msgs/CancelGoal): the navigator's cancel (`<robot>/navigate/cancel`);
  a zero goal id cancels every goal (accepted before the stamp, when it is not zero);
- `get_result` (NavigateToObject_GetResult): answered when the goal ends (the query is held);
- `feedback` (NavigateToObject_FeedbackMessage): each change of the goal's record while it is under
  way (its state, distance and time left, the target);
- `status` (action_msgs/GoalStatusArray, latched): every goal's state on each change.
A goal's state follows the navigator's records (`<robot>/goal/state`), so a goal asked by REST or
the dashboard shows here too (its goal id a UUID made from LiftNav's goal id), and a ROS goal in
GET /v1/robots/{robot}/goals. Requests carry rmw_zenoh's attachment (sequence number, time, the
client's GID); a reply carries the request's sequence number and the client's GID. A request
that does not decode is answered (not accepted, unknown goal), logged and counted, then dropped.
"""

import logging
import threading
import time
import uuid
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus_queries import QueryRefused, ServiceUnavailable, query_one
from liftnav.goal_record import ENDED, GoalAsk, GoalAskReply, GoalCancelRequest, GoalRecord, GoalReply, GoalState
from liftnav.messages import nav2_error_code
from liftnav.ros.interfaces import CANCEL_GOAL, navigate_to_object, rihs01
from services.ros2bridge import wire

log = logging.getLogger(__name__)

# action_msgs/GoalStatus
UNKNOWN, ACCEPTED, EXECUTING, CANCELING, SUCCEEDED, CANCELED, ABORTED = range(7)
STATUS_OF = {
    GoalState.ACCEPTED: ACCEPTED,
    GoalState.PLANNING: ACCEPTED,
    GoalState.HANDED_OVER: EXECUTING,
    GoalState.EXPLORING: EXECUTING,
    GoalState.EXECUTING: EXECUTING,
    GoalState.ARRIVED: SUCCEEDED,
    GoalState.FAILED: ABORTED,
    GoalState.CANCELED: CANCELED,
}
# action_msgs/CancelGoal's return codes
CANCEL_NONE, CANCEL_REJECTED, CANCEL_UNKNOWN_GOAL, CANCEL_TERMINATED = range(4)
ENDED_KEPT = 100  # ended goals answered to get_result and listed in the status
ASK_TIMEOUT_S = 60.0  # the gateway resolves, the planner plans the first leg
CANCEL_TIMEOUT_S = 10.0
STATUS_ARRAY = "action_msgs/msg/GoalStatusArray"
REST_GOALS = uuid.UUID("6c69667a-6e61-7600-8000-000000000000")  # the UUIDs of goals not asked from ROS


@dataclass
class RosGoal:
    goal_uuid: bytes
    accepted_ns: int
    goal_id: str | None = None  # LiftNav's, once the gateway answered
    status: int = ACCEPTED
    record: GoalRecord | None = None
    result: object | None = None  # NavigateToObject_Result once it ended
    waiting: list = field(default_factory=list)  # get_result queries held until it ends: (query, sequence, gid)
    cancel_asked: bool = False


class NavigateToObjectServer:
    def __init__(
        self,
        ros: zenoh.Session,
        bus: zenoh.Session,
        topics: wire.Topics,
        robot_id: str,
        action_name: str,
        world_frame: str,
    ) -> None:
        self.ros, self.bus, self.topics, self.robot_id = ros, bus, topics, robot_id
        self.action_name, self.world_frame = action_name.rstrip("/"), world_frame
        self.interface = navigate_to_object()
        self.types = self.interface.types
        self.goals: OrderedDict[bytes, RosGoal] = OrderedDict()
        self.by_goal_id: dict[str, bytes] = {}
        self.received: dict[str, int] = {}
        self.malformed: dict[str, int] = {}
        self._lock = threading.RLock()
        self._workers = ThreadPoolExecutor(2, thread_name_prefix="navigate-to-object")
        self._gid = wire.new_gid()
        self._sequence = 0
        self._entities: list = []
        self._status_pub = None
        self._hashes: dict[str, str] = {}
        self._asking = 0  # goal asks in flight: a record of a goal not known yet may be one of theirs
        self._unclaimed: dict[str, GoalRecord] = {}  # the newest record of each such goal

    # names, types, hashes

    def _topic(self, part: str) -> str:
        return f"{self.action_name}/_action/{part}"

    def _hash(self, typename: str) -> str:
        """The RIHS01 of one of the action's types (rosidl's, liftnav/ros/interfaces.py); Humble has none."""
        if typename not in self._hashes:
            self._hashes[typename] = (
                wire.HUMBLE_HASH if self.topics.distro == "humble" else rihs01(self.types, typename)
            )
        return self._hashes[typename]

    def endpoints(self) -> list[tuple[str, str, str, str, str]]:
        """(token kind, topic, type, hash, QoS) of each of the action's services and topics."""
        name = self.interface.name
        parts = [
            ("SS", "send_goal", name("SendGoal"), wire.DEFAULT_QOS),
            ("SS", "cancel_goal", CANCEL_GOAL, wire.DEFAULT_QOS),
            ("SS", "get_result", name("GetResult"), wire.DEFAULT_QOS),
            ("MP", "feedback", name("FeedbackMessage"), wire.DEFAULT_QOS),
            ("MP", "status", STATUS_ARRAY, wire.LATCHED_QOS),
        ]
        return [(kind, self._topic(part), msgtype, self._hash(msgtype), qos) for kind, part, msgtype, qos in parts]

    def _key(self, topic: str, msgtype: str, hash_: str | None) -> str:
        return self.topics.publication_key(topic, msgtype, hash_)

    # declaring

    def declare(self, graph: wire.Graph | None) -> list:
        handlers = {
            "send_goal": self._on_send_goal,
            "cancel_goal": self._on_cancel_goal,
            "get_result": self._on_get_result,
        }
        for kind, topic, msgtype, hash_, qos in self.endpoints():
            key = self._key(topic, msgtype, hash_)
            part = topic.rsplit("/", 1)[1]
            if kind == "SS":
                self._entities.append(
                    self.ros.declare_queryable(key, self._guarded(part, handlers[part]), complete=True)
                )
            elif part == "status":
                self._status_pub = wire.latched_publisher(self.ros, key)
                self._entities.append(self._status_pub)
            if graph is not None:
                graph.endpoint_token(kind, topic, msgtype, hash_, qos)
        self._entities.append(self.bus.declare_subscriber(keys.goal_state(self.robot_id), self._on_goal_record))
        return self._entities

    def close(self) -> None:
        self._workers.shutdown(wait=False, cancel_futures=True)
        with self._lock:
            for goal in self.goals.values():
                for query, _, _ in goal.waiting:
                    query.drop()
                goal.waiting.clear()

    def _guarded(self, part: str, handler):
        def on_query(query: zenoh.Query) -> None:
            try:
                handler(query)
            except Exception as exc:  # a bad request must never kill the bridge
                self.malformed[part] = self.malformed.get(part, 0) + 1
                log.warning(
                    "a %s request on %s failed (%s: %s); answered with the error and dropped",
                    part,
                    self.action_name,
                    type(exc).__name__,
                    exc,
                )
                query.reply_err(f"{type(exc).__name__}: {exc}")

        return on_query

    # the wire

    def _request(self, query: zenoh.Query, part: str, msgtype: str):
        """(request, sequence number, client GID), or (None, …) for one that does not decode (counted)."""
        sequence, gid = 0, bytes(wire.GID_BYTES)
        try:
            if self.topics.mode == "rmw_zenoh":
                if query.attachment is None:
                    raise ValueError("it has no rmw_zenoh attachment")
                sequence, _, gid = wire.parse_attachment(query.attachment.to_bytes())
            payload = query.payload.to_bytes() if query.payload is not None else b""
            request = self.types.deserialize_cdr(payload, msgtype)
        except Exception as exc:
            self.malformed[part] = self.malformed.get(part, 0) + 1
            log.warning(
                "a %s request on %s does not decode (%s: %s); answered and dropped",
                part,
                self.action_name,
                type(exc).__name__,
                exc,
            )
            return None, sequence, gid
        self.received[part] = self.received.get(part, 0) + 1
        return request, sequence, gid

    def _reply(self, query: zenoh.Query, msgtype: str, message, sequence: int, gid: bytes) -> None:
        payload = bytes(self.types.serialize_cdr(message, msgtype))
        if self.topics.mode == "rmw_zenoh":
            query.reply(query.key_expr, payload, attachment=wire.attachment(sequence, time.time_ns(), gid))
        else:
            query.reply(query.key_expr, payload)

    def _put(self, part: str, msgtype: str, message) -> None:
        payload = bytes(self.types.serialize_cdr(message, msgtype))
        key = self._key(self._topic(part), msgtype, self._hash(msgtype))
        publisher = self._status_pub if part == "status" else None
        with self._lock:
            self._sequence += 1
            attachment = wire.attachment(self._sequence, time.time_ns(), self._gid)
        if self.topics.mode != "rmw_zenoh":
            attachment = None
        if publisher is not None:
            publisher.put(payload, attachment=attachment)
        else:
            self.ros.put(key, payload, attachment=attachment)

    def _t(self, name: str, **values):
        return self.types.types[name](**values)

    def _time(self, ns: int):
        return self._t("builtin_interfaces/msg/Time", sec=ns // 10**9, nanosec=ns % 10**9)

    def _uuid(self, goal_uuid: bytes):
        return self._t("unique_identifier_msgs/msg/UUID", uuid=np.frombuffer(goal_uuid, np.uint8).copy())

    # send_goal

    def _on_send_goal(self, query: zenoh.Query) -> None:
        msgtype = self.interface.name("SendGoal_Request")
        request, sequence, gid = self._request(query, "send_goal", msgtype)
        response_type = self.interface.name("SendGoal_Response")
        now = time.time_ns()
        ask = None if request is None else self._ask_of(request.goal)
        if request is None or isinstance(ask, str):
            if isinstance(ask, str):
                log.warning("NavigateToObject goal rejected: %s", ask)
            self._reply(
                query, response_type, self._t(response_type, accepted=False, stamp=self._time(now)), sequence, gid
            )
            return
        goal_uuid = bytes(request.goal_id.uuid)
        with self._lock:
            if goal_uuid in self.goals:
                log.warning("NavigateToObject goal %s sent twice; the second rejected", uuid.UUID(bytes=goal_uuid))
                self._reply(
                    query, response_type, self._t(response_type, accepted=False, stamp=self._time(now)), sequence, gid
                )
                return
            self.goals[goal_uuid] = RosGoal(goal_uuid, now)
        self._reply(query, response_type, self._t(response_type, accepted=True, stamp=self._time(now)), sequence, gid)
        self._publish_status()
        self._workers.submit(self._ask, goal_uuid, ask)

    def _ask_of(self, goal) -> GoalAsk | str:
        """The GoalAsk a ROS goal stands for, or the sentence why it names no goal."""
        named = [
            n
            for n, given in (
                ("query", bool(goal.query.strip())),
                ("object_id", goal.object_id >= 0),
                ("position", goal.use_position),
            )
            if given
        ]
        if len(named) != 1:
            return f"give exactly one of query, object_id (>= 0) or position (use_position true); got {named or 'none'}"
        if goal.goal_mode not in ("approach", "centroid", ""):
            return f"goal_mode {goal.goal_mode!r} is none of approach, centroid"
        p = goal.position
        try:
            return GoalAsk(
                robot_id=self.robot_id,
                query=goal.query.strip() or None,
                object_id=goal.object_id if goal.object_id >= 0 else None,
                position=(p.x, p.y, p.z) if goal.use_position else None,
                goal_mode=goal.goal_mode or "approach",
                origin=f"ROS 2 action {self.action_name}",
            )
        except ValueError as exc:
            return str(exc).splitlines()[0]

    def _ask(self, goal_uuid: bytes, ask: GoalAsk) -> None:
        with self._lock:
            self._asking += 1
        try:
            payload = query_one(self.bus, keys.goal_ask(self.robot_id), ask.encode(), ASK_TIMEOUT_S, "gateway")
            reply = GoalAskReply.decode(payload)
        except (ServiceUnavailable, QueryRefused, ValueError) as exc:
            reply = GoalAskReply(status_code=503, message=str(exc))
        with self._lock:
            self._asking -= 1
            claimed = None if reply.record is None else self._unclaimed.pop(reply.record.goal_id, None)
            others = [] if self._asking else list(self._unclaimed.values())  # no ask in flight: REST's goals
            if not self._asking:
                self._unclaimed.clear()
            goal = self.goals.get(goal_uuid)
            if goal is not None and reply.record is None:
                self._end(goal, "refused", f"http_{reply.status_code}", reply.message, None)
            elif goal is not None:
                goal.goal_id = reply.record.goal_id
                self.by_goal_id[goal.goal_id] = goal_uuid
        for record in others:
            self._follow_record(record)
        if goal is None or reply.record is None:
            return
        self._follow(goal_uuid, reply.record)
        if claimed is not None:  # the navigator's records of it that came before the gateway's answer
            self._follow(goal_uuid, claimed)
        if goal.cancel_asked and goal.result is None:
            self._workers.submit(self._cancel_liftnav, goal)

    # the navigator's records

    def _on_goal_record(self, sample: zenoh.Sample) -> None:
        try:
            record = GoalRecord.decode(sample.payload.to_bytes())
        except ValueError as exc:
            self.malformed["goal_state"] = self.malformed.get("goal_state", 0) + 1
            log.warning("a goal record on the bus does not decode (%s); dropped", exc)
            return
        with self._lock:
            if record.goal_id not in self.by_goal_id and self._asking:  # perhaps an ask's, not answered yet
                self._unclaimed[record.goal_id] = record
                return
        self._follow_record(record)

    def _follow_record(self, record: GoalRecord) -> None:
        with self._lock:
            goal_uuid = self.by_goal_id.get(record.goal_id)
            if goal_uuid is None:  # a goal asked by REST or the dashboard: shown to ROS too
                goal_uuid = uuid.uuid5(REST_GOALS, record.goal_id).bytes
                if goal_uuid not in self.goals:
                    self.goals[goal_uuid] = RosGoal(goal_uuid, record.created_ns, goal_id=record.goal_id)
                self.by_goal_id[record.goal_id] = goal_uuid
        self._follow(goal_uuid, record)

    def _follow(self, goal_uuid: bytes, record: GoalRecord) -> None:
        with self._lock:
            goal = self.goals.get(goal_uuid)
            if goal is None or goal.result is not None:
                return
            if goal.record is not None and _older(record, goal.record):
                return  # the ask's reply after the navigator's newer record
            goal.record = record
            if record.status in ENDED:
                outcome = {GoalState.ARRIVED: "arrived", GoalState.CANCELED: "canceled"}.get(record.status, "failed")
                self._end(goal, outcome, record.reason or "", record.message, record)
                return
            status = STATUS_OF[record.status]
            if goal.cancel_asked and status == EXECUTING:
                status = CANCELING
            changed, goal.status = status != goal.status, status
        self._publish_feedback(goal, record)
        if changed:
            self._publish_status()

    def _end(self, goal: RosGoal, outcome: str, reason: str, message: str, record: GoalRecord | None) -> None:
        """Under the lock: the goal's result, its held get_result queries answered, the status out."""
        goal.status = {"arrived": SUCCEEDED, "canceled": CANCELED}.get(outcome, ABORTED)
        goal.result = self._result(goal, outcome, reason, message, record)
        response_type = self.interface.name("GetResult_Response")
        for query, sequence, gid in goal.waiting:
            self._reply(
                query, response_type, self._t(response_type, status=goal.status, result=goal.result), sequence, gid
            )
            query.drop()
        goal.waiting.clear()
        ended = [u for u, g in self.goals.items() if g.result is not None]
        for old in ended[: max(0, len(ended) - ENDED_KEPT)]:
            dropped = self.goals.pop(old)
            self.by_goal_id.pop(dropped.goal_id, None)
        log.info(
            "NavigateToObject goal %s (%s) ended %s%s",
            uuid.UUID(bytes=goal.goal_uuid),
            goal.goal_id,
            outcome,
            f": {message}" if message else "",
        )
        self._publish_status()

    def _result(self, goal: RosGoal, outcome: str, reason: str, message: str, record: GoalRecord | None):
        target = record.target if record is not None else None
        end = record.goal_position if record is not None and record.goal_position else None
        pose = self._t(
            "geometry_msgs/msg/Pose",
            position=self._t("geometry_msgs/msg/Point", x=0.0, y=0.0, z=0.0),
            orientation=self._t("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0),
        )
        if end is not None:
            yaw = 0.0
            if target is not None and target.position is not None:
                yaw = float(np.arctan2(target.position[1] - end[1], target.position[0] - end[0]))
            pose = self._t(
                "geometry_msgs/msg/Pose",
                position=self._t("geometry_msgs/msg/Point", x=end[0], y=end[1], z=end[2]),
                orientation=self._t(
                    "geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2))
                ),
            )
        header = self._t("std_msgs/msg/Header", stamp=self._time(time.time_ns()), frame_id=self.world_frame)
        code = (
            0
            if outcome in ("arrived", "canceled")
            else (record.nav2_error_code if record is not None and record.nav2_error_code else nav2_error_code(reason))
        )
        return self._t(
            self.interface.name("Result"),
            outcome=outcome,
            reason=reason,
            message=message,
            error_code=int(code),
            goal_id=goal.goal_id or "",
            object_id=-1 if target is None or target.object_id is None else int(target.object_id),
            label="" if target is None or target.label is None else target.label,
            goal_pose=self._t("geometry_msgs/msg/PoseStamped", header=header, pose=pose),
        )

    def _publish_feedback(self, goal: RosGoal, record: GoalRecord) -> None:
        target = record.target
        position = target.position if target is not None and target.position is not None else (0.0, 0.0, 0.0)
        feedback = self._t(
            self.interface.name("Feedback"),
            status=str(record.status),
            distance_remaining_m=-1.0 if record.distance_remaining_m is None else record.distance_remaining_m,
            eta_s=-1.0 if record.eta_s is None else record.eta_s,
            object_id=-1 if target is None or target.object_id is None else int(target.object_id),
            label="" if target is None or target.label is None else target.label,
            target=self._t("geometry_msgs/msg/Point", x=float(position[0]), y=float(position[1]), z=float(position[2])),
        )
        message_type = self.interface.name("FeedbackMessage")
        message = self._t(message_type, goal_id=self._uuid(goal.goal_uuid), feedback=feedback)
        self._put("feedback", message_type, message)

    def _publish_status(self) -> None:
        with self._lock:
            statuses = [
                self._t(
                    "action_msgs/msg/GoalStatus",
                    goal_info=self._t(
                        "action_msgs/msg/GoalInfo", goal_id=self._uuid(g.goal_uuid), stamp=self._time(g.accepted_ns)
                    ),
                    status=g.status,
                )
                for g in self.goals.values()
            ]
        self._put("status", STATUS_ARRAY, self._t(STATUS_ARRAY, status_list=statuses))

    # get_result

    def _on_get_result(self, query: zenoh.Query) -> None:
        request, sequence, gid = self._request(query, "get_result", self.interface.name("GetResult_Request"))
        response_type = self.interface.name("GetResult_Response")
        empty = self._t(response_type, status=UNKNOWN, result=self._empty_result())
        if request is None:
            self._reply(query, response_type, empty, sequence, gid)
            return
        with self._lock:
            goal = self.goals.get(bytes(request.goal_id.uuid))
            if goal is None:
                self._reply(query, response_type, empty, sequence, gid)
            elif goal.result is not None:
                self._reply(
                    query, response_type, self._t(response_type, status=goal.status, result=goal.result), sequence, gid
                )
            else:
                goal.waiting.append((query, sequence, gid))  # answered when it ends

    def _empty_result(self):
        return self._result(RosGoal(bytes(16), 0), "", "", "", None)

    # cancel_goal

    def _on_cancel_goal(self, query: zenoh.Query) -> None:
        request, sequence, gid = self._request(query, "cancel_goal", f"{CANCEL_GOAL}_Request")
        response_type = f"{CANCEL_GOAL}_Response"
        if request is None:
            self._reply(
                query,
                response_type,
                self._t(response_type, return_code=CANCEL_REJECTED, goals_canceling=[]),
                sequence,
                gid,
            )
            return
        wanted = bytes(request.goal_info.goal_id.uuid)
        before_ns = request.goal_info.stamp.sec * 10**9 + request.goal_info.stamp.nanosec
        with self._lock:
            if any(wanted):
                goal = self.goals.get(wanted)
                chosen = [] if goal is None else [goal]
                code = CANCEL_UNKNOWN_GOAL if goal is None else CANCEL_TERMINATED if goal.result is not None else None
            else:
                chosen, code = list(self.goals.values()), None
            if before_ns:
                chosen += [g for g in self.goals.values() if g.accepted_ns <= before_ns and g not in chosen]
            canceling = [g for g in chosen if g.result is None]
            for goal in canceling:
                goal.cancel_asked, goal.status = True, CANCELING
            if code is None:
                code = CANCEL_NONE if canceling else CANCEL_REJECTED
        infos = [
            self._t("action_msgs/msg/GoalInfo", goal_id=self._uuid(g.goal_uuid), stamp=self._time(g.accepted_ns))
            for g in canceling
        ]
        self._reply(
            query, response_type, self._t(response_type, return_code=code, goals_canceling=infos), sequence, gid
        )
        if canceling:
            self._publish_status()
        for goal in canceling:
            if goal.goal_id is not None:  # else canceled once the gateway answers (_ask)
                self._workers.submit(self._cancel_liftnav, goal)

    def _cancel_liftnav(self, goal: RosGoal) -> None:
        request = GoalCancelRequest(robot_id=self.robot_id, goal_id=goal.goal_id)
        try:
            payload = query_one(
                self.bus, keys.navigate_cancel(self.robot_id), request.encode(), CANCEL_TIMEOUT_S, "navigator"
            )
            reply = GoalReply.decode(payload)
        except (ServiceUnavailable, QueryRefused, ValueError) as exc:
            log.warning("NavigateToObject cancel of %s: %s", goal.goal_id, exc)
            return
        if reply.record is not None:
            self._follow(goal.goal_uuid, reply.record)
        else:
            log.info("NavigateToObject cancel of %s: %s (%s)", goal.goal_id, reply.refusal, reply.message)

    def describe(self) -> dict:
        with self._lock:
            active = sum(1 for g in self.goals.values() if g.result is None)
        return {
            "action": self.action_name,
            "received": dict(self.received),
            "malformed": dict(self.malformed),
            "goals_active": active,
            "goals_known": len(self.goals),
        }


# how far along a goal under way is: a record of a lower rank than the one held is older (the
# gateway's reply to the ask, with the first leg's state, after the navigator's update of it)
_RANK = {
    GoalState.ACCEPTED: 0,
    GoalState.PLANNING: 1,
    GoalState.HANDED_OVER: 2,
    GoalState.EXPLORING: 2,
    GoalState.EXECUTING: 3,
}


def _older(record: GoalRecord, than: GoalRecord) -> bool:
    return record.status not in ENDED and _RANK[record.status] < _RANK.get(than.status, 4)
