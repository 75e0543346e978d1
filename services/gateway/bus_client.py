"""The gateway's side of the bus: robot poses, registries, maps and goal records as they are
published (each also an event for the dashboard); the queries the REST handlers make of the
lifter (objects), planner (route lengths), navigator (goals), mapper and splatter."""

import json
import logging
import re
import threading

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, decode_or_drop, subscribe
from liftnav.bus_queries import QueryRefused, ServiceTimeout, ServiceUnavailable, query_one
from liftnav.goal_record import GoalCancelRequest, GoalRecord, GoalRecords, GoalReply, NavigateRequest
from liftnav.map_follower import MapFollower
from liftnav.messages import (
    ID_PATTERN,
    MapSlices,
    MapView,
    ObjectChange,
    ObjectHistory,
    ObjectInstance,
    ObjectList,
    PlanReply,
    PlanRequest,
    RobotPose,
    SplatRenderRequest,
    SplatView,
)
from services.gateway.camera import CameraFeed
from services.gateway.events import EventHub
from services.gateway.schemas import ObjectChangeOut, ObjectOut

__all__ = ["GatewayBus", "QueryRefused", "ServiceTimeout", "ServiceUnavailable"]
log = logging.getLogger(__name__)


class GatewayBus:
    """Poses, registries and maps of every robot as they are published (each change also goes to
    the event hub), and the queries the REST handlers make."""

    def __init__(
        self,
        session: zenoh.Session,
        *,
        plan_timeout_s: float,
        registry_timeout_s: float,
        events: EventHub,
        view_timeout_s: float = 20.0,
        navigate_timeout_s: float = 30.0,
    ) -> None:
        self.session = session
        self.plan_timeout_s = plan_timeout_s
        self.navigate_timeout_s = navigate_timeout_s
        self.view_timeout_s = view_timeout_s
        self.registry_timeout_s = registry_timeout_s
        self.events = events
        self.counters = BusCounters()
        self.maps = MapFollower(session, self.counters)
        self.camera = CameraFeed(session, self.counters)  # subscribed to while the dashboard shows it
        self._lock = threading.Lock()
        self._poses: dict[str, RobotPose] = {}
        self._registries: dict[str, ObjectList] = {}
        self._subscribers = [
            subscribe(session, keys.pose(keys.ANY_ROBOT), RobotPose, self._on_pose, self.counters),
            subscribe(session, keys.objects(keys.ANY_ROBOT), ObjectList, self._on_objects, self.counters),
            subscribe(session, keys.map_slices(keys.ANY_ROBOT), MapSlices, self._on_slices, self.counters),
            subscribe(session, keys.goal_state(keys.ANY_ROBOT), GoalRecord, self._on_goal, self.counters),
            subscribe(session, keys.object_changes(keys.ANY_ROBOT), ObjectChange, self._on_change, self.counters),
        ]
        self.on_goal = lambda record: None  # the app's: its plan metrics

    def close(self) -> None:
        self.camera.close()
        for subscriber in self._subscribers:
            subscriber.undeclare()

    def _on_pose(self, _key: str, message: RobotPose) -> None:
        with self._lock:
            self._poses[message.robot_id] = message
        position = [row[3] for row in message.world_from_base[:3]]
        self.events.publish("pose", {"robot_id": message.robot_id, "position": position, "stamp_ns": message.stamp_ns})

    def _on_objects(self, _key: str, message: ObjectList) -> None:
        with self._lock:
            previous = self._registries.get(message.robot_id)
            self._registries[message.robot_id] = message
        if previous is None or previous.version != message.version:
            objects = [ObjectOut.from_instance(o).model_dump() for o in message.objects]
            self.events.publish(
                "objects", {"robot_id": message.robot_id, "version": message.version, "objects": objects}
            )

    def _on_change(self, _key: str, message: ObjectChange) -> None:
        self.events.publish(
            "object_change", {"robot_id": message.robot_id, **ObjectChangeOut.from_change(message).model_dump()}
        )

    def _on_goal(self, _key: str, message: GoalRecord) -> None:
        self.on_goal(message)
        self.events.publish("goal", message.model_dump(mode="json"))

    def _on_slices(self, key: str, message: MapSlices) -> None:
        self.maps.on_slices(key, message)
        self.events.publish(
            "map", {"robot_id": message.robot_id, "map_version": message.map_version, "stamp_ns": message.stamp_ns}
        )

    def registry(self, robot_id: str) -> ObjectList | None:
        """The last registry the robot's lifter published."""
        with self._lock:
            return self._registries.get(robot_id)

    def services(self, timeout_s: float = 1.0) -> list[dict]:
        """Every running service instance (live presence token), with what its status query says."""
        instances: dict[tuple[str, str], dict] = {}
        for reply in self.session.liveliness().get(keys.ALIVE_ALL, timeout=timeout_s):
            if reply.ok is not None:
                service, instance = str(reply.ok.key_expr).split("/")[3:5]
                instances[(service, instance)] = {"service": service, "instance": instance, "alive": True}
        for reply in self.session.get(keys.STATUS_ALL, timeout=timeout_s):
            if reply.ok is None:
                continue
            service, instance = str(reply.ok.key_expr).split("/")[3:5]
            try:
                status = json.loads(reply.ok.payload.to_bytes())
            except ValueError:
                log.warning("%s/%s answered a status that is not JSON", service, instance)
                continue
            row = instances.setdefault((service, instance), {"service": service, "instance": instance, "alive": False})
            row["status"] = status
        return [instances[k] for k in sorted(instances)]

    def robots(self) -> dict[str, RobotPose]:
        with self._lock:
            return dict(self._poses)

    def position_of(self, robot_id: str) -> np.ndarray | None:
        pose = self.robots().get(robot_id)
        return None if pose is None else np.asarray(pose.world_from_base)[:3, 3]

    def _get_one(self, selector: str, payload: bytes | None, timeout_s: float, what: str) -> bytes:
        return query_one(self.session, selector, payload, timeout_s, what)

    def objects(
        self, robot_id: str, *, label: str | None = None, near: str | None = None, radius_m: float | None = None
    ) -> list[ObjectInstance]:
        """The lifter's registry, filtered by it: label, near=x,y,z (nearest first), radius_m."""
        filters = {"label": label, "near": near, "radius_m": radius_m}
        parameters = ";".join(f"{k}={v}" for k, v in filters.items() if v is not None)
        selector = keys.objects(robot_id) + (f"?{parameters}" if parameters else "")
        payload = self._get_one(selector, None, self.registry_timeout_s, f"lifter of {robot_id}")
        message = decode_or_drop(payload, ObjectList, keys.objects(robot_id), self.counters)
        if message is None:
            raise ServiceUnavailable(f"the lifter of {robot_id} answered with a malformed registry")
        return message.objects

    def object_history(self, robot_id: str, object_id: int) -> list[ObjectChange]:
        """One object's changes, oldest first; QueryRefused (the lifter's sentence) for an id it
        never held."""
        selector = f"{keys.object_history(robot_id)}?id={object_id}"
        payload = self._get_one(selector, None, self.registry_timeout_s, f"lifter of {robot_id}")
        message = decode_or_drop(payload, ObjectHistory, keys.object_history(robot_id), self.counters)
        if message is None:
            raise ServiceUnavailable(f"the lifter of {robot_id} answered with a malformed object history")
        return message.changes

    def plan(self, request: PlanRequest) -> PlanReply:
        payload = self._get_one(keys.plan(request.robot_id), request.encode(), self.plan_timeout_s, "planner")
        reply = decode_or_drop(payload, PlanReply, keys.plan(request.robot_id), self.counters)
        if reply is None:
            raise ServiceUnavailable("the planner answered with a malformed reply")
        return reply

    def snapshot(self, robot_id: str, timeout_s: float = 30.0) -> str:
        """Has the robot's mapper save a snapshot now; the path it wrote, on the mapper's disk."""
        return self._get_one(keys.map_snapshot(robot_id), None, timeout_s, f"mapper of {robot_id}").decode()

    @staticmethod
    def _splatter(robot_id: str) -> str:
        return f"splatter of {robot_id} (liftnav up --with splatter; the compose profile splat)"

    def splat_view(self, request: SplatRenderRequest) -> SplatView:
        selector, what = keys.splat_render(request.robot_id), self._splatter(request.robot_id)
        payload = self._get_one(selector, request.encode(), self.view_timeout_s, what)
        view = decode_or_drop(payload, SplatView, keys.splat_render(request.robot_id), self.counters)
        if view is None:
            raise ServiceUnavailable(f"the splatter of {request.robot_id} answered with a malformed view")
        return view

    def map_view(self, request: SplatRenderRequest) -> MapView:
        """The mapper's view: its TSDF's fused colour from the pose asked."""
        selector = keys.map_view(request.robot_id)
        payload = self._get_one(selector, request.encode(), self.view_timeout_s, f"mapper of {request.robot_id}")
        view = decode_or_drop(payload, MapView, selector, self.counters)
        if view is None:
            raise ServiceUnavailable(f"the mapper of {request.robot_id} answered with a malformed view")
        return view

    def splat_ply(self, robot_id: str) -> bytes:
        return self._get_one(keys.splat_ply(robot_id), None, self.view_timeout_s, self._splatter(robot_id))

    def _goal_reply(self, selector: str, payload: bytes) -> GoalReply:
        answer = self._get_one(selector, payload, self.navigate_timeout_s, "navigator")
        reply = decode_or_drop(answer, GoalReply, selector, self.counters)
        if reply is None:
            raise ServiceUnavailable("the navigator answered with a malformed reply")
        return reply

    def navigate(self, request: NavigateRequest) -> GoalReply:
        """A new goal, after its first leg (the navigator's)."""
        return self._goal_reply(keys.navigate(request.robot_id), request.encode())

    def cancel_goal(self, robot_id: str, goal_id: str) -> GoalReply:
        if not all(re.fullmatch(ID_PATTERN, i) for i in (robot_id, goal_id)):
            return GoalReply(refusal="unknown_goal", message=f"robot {robot_id!r} has no goal {goal_id!r}")
        request = GoalCancelRequest(robot_id=robot_id, goal_id=goal_id)
        return self._goal_reply(keys.navigate_cancel(robot_id), request.encode())

    def goals(self, robot_id: str, *, goal_id: str | None = None) -> list[GoalRecord]:
        """The robot's goal records, oldest first (one: goal_id's), from the navigator."""
        if not all(re.fullmatch(ID_PATTERN, i) for i in (robot_id, goal_id or "g")):
            return []  # no robot or goal has such an id
        selector = keys.goals(robot_id) + ("" if goal_id is None else f"?goal_id={goal_id}")
        answer = self._get_one(selector, None, self.registry_timeout_s, "navigator")
        records = decode_or_drop(answer, GoalRecords, keys.goals(robot_id), self.counters)
        if records is None:
            raise ServiceUnavailable("the navigator answered with malformed goal records")
        return records.goals
