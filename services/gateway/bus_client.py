"""The gateway's side of the bus: latest robot poses, registry and plan queries, trajectories."""

import json
import logging
import threading
import time

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, decode_or_drop, put, subscribe
from liftnav.map_follower import MapFollower
from liftnav.messages import (
    GoalCancel,
    GoalProgress,
    MapSlices,
    ObjectInstance,
    ObjectList,
    PlanReply,
    PlanRequest,
    RobotPose,
    SplatRenderRequest,
    SplatView,
    Trajectory,
)
from services.gateway.events import EventHub
from services.gateway.schemas import ObjectOut

log = logging.getLogger(__name__)


class ServiceUnavailable(Exception):
    """A service did not answer on the bus."""


class ServiceTimeout(ServiceUnavailable):
    """A service is on the bus but did not answer within the query's timeout (a REST 504)."""


ZENOH_TIMEOUT = "Timeout"  # the error reply Zenoh itself gives a query nobody answered in time


class QueryRefused(Exception):
    """A service answered that the query itself is wrong (its sentence is the message)."""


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
    ) -> None:
        self.session = session
        self.plan_timeout_s = plan_timeout_s
        self.view_timeout_s = view_timeout_s
        self.registry_timeout_s = registry_timeout_s
        self.events = events
        self.counters = BusCounters()
        self.maps = MapFollower(session, self.counters)
        self._lock = threading.Lock()
        self._poses: dict[str, RobotPose] = {}
        self._previous_poses: dict[str, RobotPose] = {}
        self._velocity_estimated: set[str] = set()
        self._heights_m: dict[str, tuple[float, int]] = {}  # per robot: the sum of its poses' z, how many
        self._registries: dict[str, ObjectList] = {}
        self._subscribers = [
            subscribe(session, keys.pose(keys.ANY_ROBOT), RobotPose, self._on_pose, self.counters),
            subscribe(session, keys.objects(keys.ANY_ROBOT), ObjectList, self._on_objects, self.counters),
            subscribe(session, keys.map_slices(keys.ANY_ROBOT), MapSlices, self._on_slices, self.counters),
            subscribe(session, keys.goal_progress(keys.ANY_ROBOT), GoalProgress, self._on_progress, self.counters),
        ]
        self.on_goal_progress = lambda progress: None  # the app's: records it with the goal

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()

    def _on_pose(self, _key: str, message: RobotPose) -> None:
        with self._lock:
            if message.robot_id in self._poses:
                self._previous_poses[message.robot_id] = self._poses[message.robot_id]
            self._poses[message.robot_id] = message
            total, count = self._heights_m.get(message.robot_id, (0.0, 0))
            self._heights_m[message.robot_id] = (total + message.world_from_base[2][3], count + 1)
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

    def _on_progress(self, _key: str, message: GoalProgress) -> None:
        self.on_goal_progress(message)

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

    def mean_height_m(self, robot_id: str) -> float | None:
        """The mean z of the robot's poses so far (world frame), None before its first."""
        with self._lock:
            total, count = self._heights_m.get(robot_id, (0.0, 0))
        return total / count if count else None

    def position_of(self, robot_id: str) -> np.ndarray | None:
        pose = self.robots().get(robot_id)
        return None if pose is None else np.asarray(pose.world_from_base)[:3, 3]

    def state_of(self, robot_id: str) -> tuple[np.ndarray, np.ndarray | None, int]:
        """(position, velocity, the pose's stamp) of the robot's last pose. A robot whose poses
        carry no velocity gets it from its last two poses (said in the log, once)."""
        with self._lock:
            pose, previous = self._poses[robot_id], self._previous_poses.get(robot_id)
        position = np.asarray(pose.world_from_base)[:3, 3]
        if pose.velocity_world_mps is not None:
            return position, np.asarray(pose.velocity_world_mps), pose.stamp_ns
        if robot_id not in self._velocity_estimated:
            self._velocity_estimated.add(robot_id)
            log.info("robot %s publishes no velocity with its poses: replans take it from its last two poses", robot_id)
        if previous is None or pose.stamp_ns <= previous.stamp_ns:
            return position, None, pose.stamp_ns
        seconds = (pose.stamp_ns - previous.stamp_ns) / 1e9
        return position, (position - np.asarray(previous.world_from_base)[:3, 3]) / seconds, pose.stamp_ns

    def wait_at_rest(self, robot_id: str, *, timeout_s: float, still_m: float = 0.01, over_s: float = 0.3) -> bool:
        """Waits until the robot's pose has moved less than still_m over over_s; False after timeout_s."""
        deadline = time.monotonic() + timeout_s
        held = None  # (position, since when)
        while time.monotonic() < deadline:
            position, now = self.position_of(robot_id), time.monotonic()
            if held is None or position is None or np.linalg.norm(position - held[0]) > still_m:
                held = None if position is None else (position, now)
            elif now - held[1] >= over_s:
                return True
            time.sleep(0.05)
        return False

    def _get_one(self, selector: str, payload: bytes | None, timeout_s: float, what: str) -> bytes:
        refusal = None
        started = time.monotonic()
        for reply in self.session.get(selector, payload=payload, timeout=timeout_s):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
            refusal = reply.err.payload.to_string()
        waited_s = time.monotonic() - started
        timed_out = waited_s >= 0.9 * timeout_s
        if refusal is not None and not (timed_out and refusal == ZENOH_TIMEOUT):
            raise QueryRefused(refusal)
        if not timed_out:  # the bus ended the query at once: nothing serves it
            raise ServiceUnavailable(f"no {what} is running: nothing on the bus serves {selector.split('?')[0]}")
        raise ServiceTimeout(f"the {what} did not answer within {timeout_s:.1f} s")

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

    def splat_ply(self, robot_id: str) -> bytes:
        return self._get_one(keys.splat_ply(robot_id), None, self.view_timeout_s, self._splatter(robot_id))

    def publish_trajectory(self, trajectory: Trajectory) -> None:
        put(self.session, keys.trajectory(trajectory.robot_id), trajectory.encode())

    def publish_cancel(self, robot_id: str, goal_id: str) -> None:
        put(self.session, keys.goal_cancel(robot_id), GoalCancel(robot_id=robot_id, goal_id=goal_id).encode())
