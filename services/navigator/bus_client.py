"""The navigator's side of the bus: each robot's poses (position, velocity, mean height), its
registry and map version as they are published; the planner's plan and check queries; what is
published to the robot (trajectories, cancels) and to everyone (goal records)."""

import logging
import threading
import time

import numpy as np
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, decode_or_drop, put, subscribe
from liftnav.bus_queries import QueryRefused, ServiceTimeout, ServiceUnavailable, query_one
from liftnav.goal_record import GoalRecord
from liftnav.messages import (
    GoalCancel,
    GoalProgress,
    MapSlices,
    ObjectList,
    PeopleSeen,
    PlanReply,
    PlanRequest,
    RobotPose,
    Trajectory,
    TrajectoryCheck,
    TrajectoryCheckReply,
)

__all__ = ["NavigatorBus", "QueryRefused", "ServiceTimeout", "ServiceUnavailable"]
log = logging.getLogger(__name__)


class NavigatorBus:
    """on_progress(GoalProgress) is called from Zenoh's thread for each robot's progress."""

    def __init__(self, session: zenoh.Session, *, plan_timeout_s: float, check_timeout_s: float) -> None:
        self.session, self.plan_timeout_s, self.check_timeout_s = session, plan_timeout_s, check_timeout_s
        self.counters = BusCounters()
        self._lock = threading.Lock()
        self._poses: dict[str, RobotPose] = {}
        self._previous_poses: dict[str, RobotPose] = {}
        self._velocity_estimated: set[str] = set()
        self._heights_m: dict[str, tuple[float, int]] = {}  # per robot: the sum of its poses' z, how many
        self._registries: dict[str, ObjectList] = {}
        self._map_versions: dict[str, int] = {}
        self._people_stamps_ns: dict[str, int] = {}  # of the newest PeopleSeen: a person about moves
        self.on_progress = lambda progress: None
        any_robot = keys.ANY_ROBOT
        self._subscribers = [
            subscribe(session, keys.pose(any_robot), RobotPose, self._on_pose, self.counters),
            subscribe(session, keys.objects(any_robot), ObjectList, self._on_objects, self.counters),
            subscribe(session, keys.map_slices(any_robot), MapSlices, self._on_slices, self.counters),
            subscribe(session, keys.people(any_robot), PeopleSeen, self._on_people, self.counters),
            subscribe(session, keys.goal_progress(any_robot), GoalProgress, self._on_progress, self.counters),
        ]

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()

    # --- what the bus brings ----------------------------------------------------------------------

    def _on_pose(self, _key: str, message: RobotPose) -> None:
        with self._lock:
            if message.robot_id in self._poses:
                self._previous_poses[message.robot_id] = self._poses[message.robot_id]
            self._poses[message.robot_id] = message
            total, count = self._heights_m.get(message.robot_id, (0.0, 0))
            self._heights_m[message.robot_id] = (total + message.world_from_base[2][3], count + 1)

    def _on_objects(self, _key: str, message: ObjectList) -> None:
        with self._lock:
            self._registries[message.robot_id] = message

    def _on_slices(self, _key: str, message: MapSlices) -> None:
        with self._lock:
            self._map_versions[message.robot_id] = message.map_version

    def _on_people(self, _key: str, message: PeopleSeen) -> None:
        with self._lock:
            self._people_stamps_ns[message.robot_id] = message.stamp_ns

    def _on_progress(self, _key: str, message: GoalProgress) -> None:
        self.on_progress(message)

    # --- what the navigator reads -----------------------------------------------------------------

    def registry(self, robot_id: str) -> ObjectList | None:
        with self._lock:
            return self._registries.get(robot_id)

    def people_stamp_ns(self, robot_id: str) -> int | None:
        """The stamp of the newest people's list the robot's mapper published (None: none yet)."""
        with self._lock:
            return self._people_stamps_ns.get(robot_id)

    def map_version(self, robot_id: str) -> int | None:
        """The robot's newest map version published, None before its first."""
        with self._lock:
            return self._map_versions.get(robot_id)

    def robots(self) -> list[str]:
        with self._lock:
            return sorted(self._poses)

    def mean_height_m(self, robot_id: str) -> float | None:
        """The mean z of the robot's poses so far (world frame), None before its first."""
        with self._lock:
            total, count = self._heights_m.get(robot_id, (0.0, 0))
        return total / count if count else None

    def position_of(self, robot_id: str) -> np.ndarray | None:
        with self._lock:
            pose = self._poses.get(robot_id)
        return None if pose is None else np.asarray(pose.world_from_base)[:3, 3]

    def state_of(self, robot_id: str) -> tuple[np.ndarray, np.ndarray | None, int]:
        """(position, velocity, the pose's stamp) of the robot's last pose. A robot whose poses
        carry no velocity gets it from its last two poses (said in the log, once). KeyError for a
        robot that has published no pose."""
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

    # --- the planner's queries --------------------------------------------------------------------

    def plan(self, request: PlanRequest) -> PlanReply:
        key = keys.plan(request.robot_id)
        payload = query_one(self.session, key, request.encode(), self.plan_timeout_s + 1.0, "planner")
        reply = decode_or_drop(payload, PlanReply, key, self.counters)
        if reply is None:
            raise ServiceUnavailable("the planner answered with a malformed reply")
        return reply

    def check(self, request: TrajectoryCheck) -> TrajectoryCheckReply:
        key = keys.plan_check(request.robot_id)
        payload = query_one(self.session, key, request.encode(), self.check_timeout_s, "planner")
        reply = decode_or_drop(payload, TrajectoryCheckReply, key, self.counters)
        if reply is None:
            raise ServiceUnavailable("the planner answered a trajectory check with a malformed reply")
        return reply

    # --- what is published ------------------------------------------------------------------------

    def publish_trajectory(self, trajectory: Trajectory) -> None:
        put(self.session, keys.trajectory(trajectory.robot_id), trajectory.encode())

    def publish_cancel(self, robot_id: str, goal_id: str) -> None:
        put(self.session, keys.goal_cancel(robot_id), GoalCancel(robot_id=robot_id, goal_id=goal_id).encode())

    def publish_record(self, record: GoalRecord) -> None:
        put(self.session, keys.goal_state(record.robot_id), record.encode())
