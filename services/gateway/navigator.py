"""A goal from its first plan to its end: what the robot flies is planned, handed to it,
watched and kept right, as Nav2's NavigateToPose does for a pose.

- A leg is planned (the planner's bus query) and, when the planner verified it keeps the robot
  radius from the map, published to the robot; each goal's record says how it went.
- **Replanning.** Every new map version (looked at every CHECK_INTERVAL_S), the part of the
  trajectory still ahead of the robot is checked against the map's distance field; when it comes
  closer than the robot radius to a surface, or a newer lift moved the target object by more than
  TARGET_MOVED_M, the goal is replanned from the robot's state now (position and velocity: the
  planner carries on for the braking distance) and the record counts the replan and says why.
  A replan that fails brakes the robot and fails the goal with the planner's reason.
- **Exploration.** A goal for a class the registry does not hold is `exploring`: legs go to the
  planner's next frontier (the robot looks around at each, then reports arrived), each viewpoint
  is kept so that no later frontier is looked for from there, and as soon as the lifter holds an
  instance of the class the goal is replanned to it. When no frontier is left, or the last
  STALLED_LEGS looks added almost nothing, the goal fails `not_found`, with the volume explored.
- Progress from the robot (goal/progress) moves a goal on: executing (distance and time left)
  -> arrived; stopped without a cancel from here fails it.

Planning happens on one thread per gateway (this one's, for replans and legs after the first; the
REST handler's for the first), one robot at a time under its lock.
"""

import logging
import queue
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from liftnav.distance_field import SurfaceDistanceField, keeps_radius
from liftnav.messages import (
    ArrayBlob,
    GoalProgress,
    ObjectInstance,
    PlanReply,
    PlanRequest,
    Trajectory,
    nav2_error_code,
)
from liftnav.polyline import arclength_m, resample
from services.gateway.bus_client import GatewayBus, QueryRefused, ServiceTimeout, ServiceUnavailable
from services.gateway.goal_store import GoalStore
from services.gateway.schemas import GoalOut, Target, TrajectoryOut

log = logging.getLogger(__name__)

CHECK_INTERVAL_S = 0.25  # how often active goals are checked against new maps and registries
CLEARANCE_SPACING_M = 0.02  # the remaining trajectory is checked at least this densely
TARGET_MOVED_M = 0.3  # a target whose newer lift moved farther than this is replanned for
MIN_REPLAN_INTERVAL_S = 0.5  # no goal is replanned more often
MAX_REPLANS = 30  # a goal replanned more often than this fails (replan_limit)
EXPLORE_BAND_M = 0.5  # exploration looks for frontiers this far below and above the robot's mean height
# a start_blocked plan on a map behind the robot's pose waits this long for a newer one: a mapper
# beside other work on two cores publishes its slices seconds behind the frames
MAP_CATCH_UP_S = 8.0
# exploring stops (not_found) when the last STALLED_LEGS frontiers looked around at added less
# than STALLED_SHARE of the volume explored: what is left unknown is out of the camera's reach
STALLED_LEGS = 8
STALLED_SHARE = 0.02
SILENT_ROBOT_S = 15.0  # an exploring robot that reports no progress for this long fails the goal
FLOWN_SPACING_M = 0.1  # the flown path is kept this densely
PASSED_WINDOW = 150  # trajectory points (2-5 cm apart) searched ahead for where the robot is
ACTIVE = ("succeeded", "executing", "exploring")
TERMINAL = ("arrived", "failed", "canceled")


def known_labels(objects: list[ObjectInstance]) -> str:
    return ", ".join(sorted({o.label for o in objects})) or "none yet"


def best_instance(candidates: list[ObjectInstance], near_world_m: np.ndarray) -> ObjectInstance:
    """The best observed instance; among equals, the nearest."""
    return max(
        candidates,
        key=lambda o: (o.observations, -float(np.linalg.norm(np.asarray(o.centroid_world_m) - near_world_m))),
    )


@dataclass
class Mission:
    """What the navigator keeps of an active goal."""

    goal_id: str
    robot_id: str
    goal_mode: str  # approach | centroid (an object's, or a position's) | explore
    label: str | None = None  # exploring: the class looked for
    target: ObjectInstance | None = None  # an object goal's object, as last planned for
    position: np.ndarray | None = None  # a position goal's
    points_world_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # the leg flown
    passed: int = 0  # the leg's points the robot has passed
    robot_radius_m: float | None = None  # the planner's, from its reply: it keeps this from the map
    map_version: int = -1  # the last map version checked
    registry_version: int = -1
    last_plan_s: float = 0.0
    last_progress_s: float = 0.0
    visited: list[tuple[float, float, float]] = field(default_factory=list)  # exploration's viewpoints
    explored_m3: list[float] = field(default_factory=list)  # the volume explored as each leg was planned
    viewpoint: np.ndarray | None = None  # the frontier leg's end
    needs_leg: bool = False  # exploring: at a frontier, looked around; the next leg is due
    flown: list[list[float]] = field(default_factory=list)


def _stalled(mission: Mission) -> str | None:
    """Why exploring should stop though frontiers are left: the last STALLED_LEGS looks added
    almost nothing (None while they still add)."""
    history = mission.explored_m3
    if len(history) <= STALLED_LEGS:
        return None
    gain_m3 = history[-1] - history[-1 - STALLED_LEGS]
    if gain_m3 >= STALLED_SHARE * history[-1]:
        return None
    return (f"the last {STALLED_LEGS} frontiers looked around at added {gain_m3:.2f} m3 to the {history[-1]:.1f} m3 "
            f"explored (less than {STALLED_SHARE:.0%}): what is left unknown is out of the camera's reach")  # fmt: skip


def _clearance_m(robot_map, points_world_m: np.ndarray) -> np.ndarray:
    """(N,) the map's surface distance at the points, from the part of its field around them only."""
    cell = robot_map.cell_size_m
    cells = np.floor((points_world_m - robot_map.origin_world_m) / cell).astype(int)
    lo = np.clip(cells.min(axis=0) - 2, 0, np.array(robot_map.distance_m.shape) - 1)
    hi = np.clip(cells.max(axis=0) + 3, 1, robot_map.distance_m.shape)
    window = robot_map.distance_m[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    return SurfaceDistanceField(window, robot_map.origin_world_m + lo * cell, cell).sample(points_world_m)[0]


class Navigator:
    def __init__(self, bus: GatewayBus, goals: GoalStore, observe_plan=lambda planner, outcome, seconds: None):
        self.bus, self.goals, self.observe_plan = bus, goals, observe_plan
        self._missions: dict[str, Mission] = {}  # goal id -> mission, every active goal with a trajectory
        self._lock = threading.Lock()  # _missions
        self._robot_locks: dict[str, threading.RLock] = {}
        self._progress: queue.Queue[GoalProgress] = queue.Queue(maxsize=1000)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="navigator", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def robot_lock(self, robot_id: str) -> threading.RLock:
        with self._lock:
            return self._robot_locks.setdefault(robot_id, threading.RLock())

    # --- from the REST handlers -------------------------------------------------------------------

    def first_plan(self, goal: GoalOut, request: PlanRequest, *, target: ObjectInstance | None, label: str | None):
        """Plans a new goal's first leg (exploring when `label` is a class not seen yet) and hands it
        to the robot; the goal's record after it. Raises ServiceUnavailable / QueryRefused as
        bus.plan does, the record failed first."""
        mission = Mission(
            goal.goal_id,
            goal.robot_id,
            request.goal_mode,
            label=label,
            target=target,
            position=None if target is not None or label is not None else np.asarray(request.goal_world_m),
        )
        with self.robot_lock(goal.robot_id):
            return self._plan_leg(goal, mission, request, why=None)

    def cancel(self, goal_id: str) -> None:
        with self._lock:
            self._missions.pop(goal_id, None)

    def checked_versions(self, goal_id: str) -> tuple[int, int] | None:
        """(map version, registry version) an active goal was last checked against, -1 before the
        first; None for a goal the navigator does not watch."""
        with self._lock:
            mission = self._missions.get(goal_id)
        return None if mission is None else (mission.map_version, mission.registry_version)

    def replace_active(self, robot_id: str, new_goal_id: str) -> list[GoalOut]:
        """Cancels the goals the robot says it flies (executing, exploring): it brakes, for a new one."""
        replaced = []
        for old in self.goals.for_robot(robot_id):
            if old.status in ("executing", "exploring"):
                self.cancel(old.goal_id)
                self.bus.publish_cancel(robot_id, old.goal_id)
                self.goals.save(
                    old.model_copy(update={"status": "canceled", "message": f"replaced by goal {new_goal_id}"})
                )
                replaced.append(old)
        return replaced

    # --- from the bus ---------------------------------------------------------------------------

    def on_progress(self, progress: GoalProgress) -> None:
        try:
            self._progress.put_nowait(progress)
        except queue.Full:
            log.warning("dropped goal progress of %s: the navigator is behind", progress.robot_id)

    # --- the navigator's thread -------------------------------------------------------------------

    def _run(self) -> None:
        next_check = time.monotonic()
        while not self._stop.is_set():
            try:
                progress = self._progress.get(timeout=max(0.0, next_check - time.monotonic()))
            except queue.Empty:
                progress = None
            try:
                if progress is not None:
                    self._on_progress(progress)
                if time.monotonic() >= next_check:
                    next_check = time.monotonic() + CHECK_INTERVAL_S
                    with self._lock:
                        missions = list(self._missions.values())
                    for mission in missions:
                        self._check(mission)
            except Exception:  # a bug must not stop every goal's watch
                log.exception("the navigator failed on a goal; it goes on with the others")

    def _on_progress(self, progress: GoalProgress) -> None:
        goal = self.goals.get(progress.goal_id)
        if goal is None or goal.robot_id != progress.robot_id or goal.status not in ACTIVE:
            return  # not ours, or over: a canceled goal's robot says it stopped, which changes nothing
        with self._lock:
            mission = self._missions.get(goal.goal_id)
        update: dict = {
            "distance_remaining_m": round(progress.distance_remaining_m, 3),
            "eta_s": round(progress.eta_s, 2),
        }
        if mission is not None:
            mission.last_progress_s = time.monotonic()
            position = list(progress.position_world_m)
            if not mission.flown or np.linalg.norm(np.subtract(position, mission.flown[-1])) >= FLOWN_SPACING_M:
                mission.flown.append([round(v, 3) for v in position])
            update["flown_path"] = mission.flown
        exploring = goal.status == "exploring"
        if progress.state == "executing":
            update["status"] = "exploring" if exploring else "executing"
        elif progress.state == "arrived" and exploring and mission is not None:
            mission.visited.append(tuple(progress.position_world_m))
            mission.points_world_m, mission.needs_leg = np.zeros((0, 3)), True  # the next check plans it
            update["frontiers_visited"] = len(mission.visited)
        elif progress.state == "arrived":
            position = [round(v, 3) for v in progress.position_world_m]
            update |= {"status": "arrived", "message": f"arrived at {position}, at rest"}
            self.cancel(goal.goal_id)
        else:  # stopped without a cancel from here: the robot gave up
            update |= {"status": "failed", "reason": "stopped", "message": "the robot stopped short of the goal",
                       "nav2_error_code": nav2_error_code("stopped")}  # fmt: skip
            self.cancel(goal.goal_id)
        self.goals.save(goal.model_copy(update=update))

    def _check(self, mission: Mission) -> None:
        """Replans a mission whose trajectory the map or the registry overtook."""
        goal = self.goals.get(mission.goal_id)
        if goal is None or goal.status not in ACTIVE:
            self.cancel(mission.goal_id)
            return
        silent = not mission.needs_leg and time.monotonic() - mission.last_progress_s > SILENT_ROBOT_S
        if goal.status == "exploring" and silent:
            self._fail(goal, mission, "robot_silent", f"robot {mission.robot_id} reported no progress on its "
                       f"trajectory for {SILENT_ROBOT_S:.0f} s: exploring needs a robot that flies its trajectories "
                       "and publishes goal/progress (liftnav sim robot does)", brake=False)  # fmt: skip
            return
        if time.monotonic() - mission.last_plan_s < MIN_REPLAN_INTERVAL_S:
            return
        why = self._registry_change(mission) or self._map_change(mission)
        if why is None:
            if mission.needs_leg:
                self._next_frontier(mission)
            return
        with self.robot_lock(mission.robot_id):
            goal = self.goals.get(mission.goal_id)
            if goal is None or goal.status not in ACTIVE or mission.goal_id not in self._missions:
                return  # canceled or replaced meanwhile
            if goal.replans >= MAX_REPLANS:
                self._fail(goal, mission, "replan_limit", f"replanned {goal.replans} times; the last reason: {why}")
                return
            log.info("goal %s of %s: replanning, %s", goal.goal_id, goal.robot_id, why)
            try:
                self._plan_leg(goal, mission, self._request(goal, mission), why=why)
            except (ServiceUnavailable, QueryRefused) as exc:
                self._fail(goal, mission, "planner_unavailable", f"the replan ({why}) failed: {exc}")

    def _registry_change(self, mission: Mission) -> str | None:
        """Why the registry asks for a new plan: the class looked for was found, the target moved."""
        registry = self.bus.registry(mission.robot_id)
        if registry is None or registry.version == mission.registry_version:
            return None
        mission.registry_version = registry.version
        if mission.label is not None and mission.target is None:
            candidates = [o for o in registry.objects if o.label == mission.label]
            if not candidates:
                return None
            position = self.bus.position_of(mission.robot_id)
            mission.target = best_instance(candidates, position)
            return f"found a {mission.label} (object {mission.target.id}) while exploring"
        if mission.target is None:
            return None
        newer = next((o for o in registry.objects if o.id == mission.target.id), None)
        if newer is None:
            return None
        moved_m = float(np.linalg.norm(np.subtract(newer.centroid_world_m, mission.target.centroid_world_m)))
        if moved_m <= TARGET_MOVED_M:
            return None
        mission.target = newer
        return f"the {newer.label} (object {newer.id}) moved {moved_m:.2f} m in a newer lift"

    def _map_change(self, mission: Mission) -> str | None:
        """Why a new map version asks for a new plan: the trajectory ahead now comes too close."""
        robot_map = self.bus.maps.held(mission.robot_id)
        if robot_map is None or robot_map.version == mission.map_version or len(mission.points_world_m) < 2:
            return None
        mission.map_version = robot_map.version
        position = self.bus.position_of(mission.robot_id)
        if position is None:
            return None
        ahead = mission.points_world_m[mission.passed :]
        if len(ahead) < 2:
            return None
        window = ahead[:PASSED_WINDOW]  # the robot is somewhere on the next seconds of its leg
        mission.passed += int(np.argmin(np.linalg.norm(window - position, axis=1)))
        remaining = np.vstack([position, mission.points_world_m[mission.passed :]])
        if len(remaining) < 2 or arclength_m(remaining)[-1] < CLEARANCE_SPACING_M:
            return None
        samples = resample(remaining, CLEARANCE_SPACING_M)
        clearance = _clearance_m(robot_map, samples)
        closest = int(np.argmin(clearance))
        if keeps_radius(float(clearance[closest]), mission.robot_radius_m):
            return None
        where = np.round(samples[closest], 2).tolist()
        return (f"the trajectory ahead comes {clearance[closest]:.3f} m from a surface at {where} in map version "
                f"{robot_map.version}, closer than the robot radius {mission.robot_radius_m} m")  # fmt: skip

    def _next_frontier(self, mission: Mission) -> None:
        with self.robot_lock(mission.robot_id):
            goal = self.goals.get(mission.goal_id)
            if goal is None or goal.status != "exploring" or mission.goal_id not in self._missions:
                return
            stalled = _stalled(mission)
            if stalled is not None:
                self._fail(goal, mission, "not_found", f"no {mission.label} was found: {stalled}; "
                           f"{len(mission.visited)} frontiers were looked around at", brake=False)  # fmt: skip
                return
            explored_m3 = mission.explored_m3[-1] if mission.explored_m3 else 0.0
            log.info("goal %s of %s: exploring, frontier %d looked around at, %.1f m3 explored", goal.goal_id,
                     goal.robot_id, len(mission.visited), explored_m3)  # fmt: skip
            try:
                self._plan_leg(goal, mission, self._request(goal, mission), why=None)
            except (ServiceUnavailable, QueryRefused) as exc:
                self._fail(goal, mission, "planner_unavailable", f"planning to the next frontier failed: {exc}")

    # --- planning a leg -------------------------------------------------------------------------

    def explore_band_world_m(self, robot_id: str) -> tuple[float, float] | None:
        height = self.bus.mean_height_m(robot_id)
        return None if height is None else (height - EXPLORE_BAND_M, height + EXPLORE_BAND_M)

    def _request(self, goal: GoalOut, mission: Mission) -> PlanRequest:
        """The plan request for the mission's next leg, from the robot's state now."""
        start, velocity, _ = self.bus.state_of(mission.robot_id)
        common = dict(
            robot_id=mission.robot_id,
            request_id=goal.goal_id,
            start_world_m=tuple(start),
            start_velocity_world_mps=None if velocity is None else tuple(velocity),
            timeout_s=self.bus.plan_timeout_s,
        )
        if mission.target is not None:
            mode = "approach" if mission.goal_mode == "explore" else mission.goal_mode
            return PlanRequest(goal_object=mission.target, goal_mode=mode, **common)
        if mission.label is not None:
            return PlanRequest(
                goal_mode="explore",
                explore_band_world_m=self.explore_band_world_m(mission.robot_id),
                visited_world_m=mission.visited,
                **common,
            )
        return PlanRequest(goal_world_m=tuple(mission.position), goal_mode=mission.goal_mode, **common)

    def _map_caught_up(self, robot_id: str, pose_stamp_ns: int) -> bool:
        """Whether the map was older than the pose planned from and a newer one came within
        MAP_CATCH_UP_S: the mapper clears the robot's body at the poses it fuses, so a map behind a
        moving robot can leave it next to unknown space it has just flown through."""
        through_ns = self.bus.maps.frames_through_ns(robot_id)
        if through_ns is None or through_ns >= pose_stamp_ns:
            return False
        deadline = time.monotonic() + MAP_CATCH_UP_S
        while time.monotonic() < deadline:
            time.sleep(0.05)
            if (self.bus.maps.frames_through_ns(robot_id) or 0) >= pose_stamp_ns:
                return True
        return False

    def _plan_leg(self, goal: GoalOut, mission: Mission, request: PlanRequest, *, why: str | None) -> GoalOut:
        """Plans a leg, hands it to the robot when safe, records the outcome in the goal's record
        (a replan counts with its reason `why`); the record after it."""
        exploring = request.goal_mode == "explore"
        mission.last_plan_s = time.monotonic()
        _, _, stamp_ns = self.bus.state_of(mission.robot_id)
        try:
            reply = self.bus.plan(request)
            if reply.reason == "start_blocked" and self._map_caught_up(mission.robot_id, stamp_ns):
                log.info("goal %s: start_blocked on a map older than the robot's pose (the body not yet cleared "
                         "where it moved); planned again on the map that caught up", goal.goal_id)  # fmt: skip
                reply = self.bus.plan(request)
        except ServiceUnavailable as exc:  # down (503), or on the bus and too slow (ServiceTimeout: 504)
            reason = "timeout" if isinstance(exc, ServiceTimeout) else "planner_unavailable"
            self._fail(goal, mission, reason, str(exc), brake=why is not None)
            raise
        except QueryRefused as exc:  # the planner refused the request the gateway built: versions disagree
            self._fail(goal, mission, "planner_refused", str(exc), brake=why is not None)
            raise
        if reply.reason == "busy":  # back-pressure: a first plan is refused, not failed; a later one tries again
            if why is None and not mission.needs_leg:
                self.goals.save(
                    goal.model_copy(update={"status": "failed", "reason": "busy", "message": reply.message})
                )
            return goal
        safe = reply.ok and reply.verified
        outcome = "succeeded" if safe else ("unsafe_trajectory" if reply.ok else str(reply.reason))
        self.observe_plan(reply.planner, outcome, reply.planning_time_ms / 1000)
        update = self._reply_fields(reply, safe, outcome)
        if why is not None:
            update |= {"replans": goal.replans + 1, "replan_reasons": (goal.replan_reasons + [why])[-10:]}
        if exploring:
            update |= self._exploration_fields(reply, goal, mission)
        if mission.target is not None:  # found while exploring, or moved
            update["target"] = Target(
                object_id=mission.target.id, label=mission.target.label, position=list(mission.target.centroid_world_m)
            )
        if safe:
            points, times = reply.points_world_m.to_array(), reply.times_s.to_array()
            mission.points_world_m, mission.passed = points, 0
            mission.robot_radius_m = reply.robot_radius_m
            mission.viewpoint = points[-1] if exploring else None
            mission.last_progress_s, mission.needs_leg = time.monotonic(), False
            update |= {
                "status": "exploring" if exploring else ("executing" if why is not None else "succeeded"),
                "goal_position": list(reply.goal_world_m),
                "trajectory": TrajectoryOut(points=points.tolist(), times_s=times.tolist()),
            }
            with self._lock:
                self._missions[goal.goal_id] = mission
            self.bus.publish_trajectory(
                Trajectory(
                    robot_id=goal.robot_id,
                    goal_id=goal.goal_id,
                    planner=reply.planner,
                    points_world_m=ArrayBlob.from_array(points),
                    times_s=ArrayBlob.from_array(times),
                    start_stamp_ns=None if request.start_velocity_world_mps is None else stamp_ns,
                    look_around_at_end=exploring,
                )
            )
        else:
            self.cancel(goal.goal_id)
            if why is not None or mission.needs_leg:  # it flies (or holds at) an older leg: stop it there
                self.bus.publish_cancel(goal.robot_id, goal.goal_id)
        goal = goal.model_copy(update=update)
        self.goals.save(goal)
        return goal

    def _reply_fields(self, reply: PlanReply, safe: bool, outcome: str) -> dict:
        update = {
            "planner": reply.planner,
            "fallback_reason": reply.fallback_reason,
            "planning_time_ms": reply.planning_time_ms,
            "message": reply.message,
            "min_clearance_m": reply.min_clearance_m,
            "verified": reply.verified if reply.ok else None,
            "nav2_error_code": nav2_error_code(None if safe else outcome),
        }
        if reply.ok and not safe:  # never handed to the robot: it does not keep the robot radius in the map
            update |= {
                "status": "failed",
                "reason": "unsafe_trajectory",
                "message": f"the planner's trajectory comes {reply.min_clearance_m:.3f} m from a mapped surface, "
                f"closer than the robot radius, so it was not handed to the robot ({reply.planner}: {reply.message})",
            }
        elif not reply.ok:
            update |= {"status": "failed", "reason": reply.reason}
        return update

    def _exploration_fields(self, reply: PlanReply, goal: GoalOut, mission: Mission) -> dict:
        update: dict = {"frontiers_visited": len(mission.visited)}
        if reply.explored_m3 is not None:
            update["explored_m3"] = round(reply.explored_m3, 2)
            mission.explored_m3.append(reply.explored_m3)
        if reply.frontiers_world_m is not None:
            update["frontiers"] = np.round(reply.frontiers_world_m.to_array(), 3).tolist()
        if reply.reason == "no_frontier":
            update |= {
                "status": "failed",
                "reason": "not_found",
                "frontiers": [],
                "message": f"no {mission.label} was found: {reply.message}; {len(mission.visited)} frontiers "
                "were looked around at",
                "nav2_error_code": nav2_error_code("not_found"),
            }
        return update

    def _fail(self, goal: GoalOut, mission: Mission, reason: str, message: str, *, brake: bool = True) -> None:
        self.cancel(goal.goal_id)
        if brake:
            self.bus.publish_cancel(goal.robot_id, goal.goal_id)
        current = self.goals.get(goal.goal_id) or goal
        update = {"status": "failed", "reason": reason, "message": message, "nav2_error_code": nav2_error_code(reason)}
        self.goals.save(current.model_copy(update=update))
