"""The gateway's side of the bus: latest robot poses, registry and plan queries, trajectories."""

import logging
import threading

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, decode_or_drop, subscribe
from liftnav.messages import ObjectInstance, ObjectList, PlanReply, PlanRequest, RobotPose, Trajectory

log = logging.getLogger(__name__)


class ServiceUnavailable(Exception):
    """A service did not answer on the bus."""


class QueryRefused(Exception):
    """A service answered that the query itself is wrong (its sentence is the message)."""


class GatewayBus:
    def __init__(self, session: zenoh.Session, *, plan_timeout_s: float, registry_timeout_s: float) -> None:
        self.session = session
        self.plan_timeout_s = plan_timeout_s
        self.registry_timeout_s = registry_timeout_s
        self.counters = BusCounters()
        self._lock = threading.Lock()
        self._poses: dict[str, RobotPose] = {}
        self._subscriber = subscribe(session, keys.pose(keys.ANY_ROBOT), RobotPose, self._on_pose, self.counters)

    def close(self) -> None:
        self._subscriber.undeclare()

    def _on_pose(self, _key: str, message: RobotPose) -> None:
        with self._lock:
            self._poses[message.robot_id] = message

    def robots(self) -> dict[str, RobotPose]:
        with self._lock:
            return dict(self._poses)

    def position_of(self, robot_id: str) -> np.ndarray | None:
        pose = self.robots().get(robot_id)
        return None if pose is None else np.asarray(pose.world_from_base)[:3, 3]

    def _get_one(self, selector: str, payload: bytes | None, timeout_s: float, what: str) -> bytes:
        refusal = None
        for reply in self.session.get(selector, payload=payload, timeout=timeout_s):
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
            refusal = reply.err.payload.to_string()
        if refusal is not None:
            raise QueryRefused(refusal)
        raise ServiceUnavailable(f"the {what} did not answer within {timeout_s:.1f} s")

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

    def publish_trajectory(self, trajectory: Trajectory) -> None:
        self.session.put(keys.trajectory(trajectory.robot_id), trajectory.encode())
