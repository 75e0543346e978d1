"""A goal from acceptance to its end, as Nav2's bt_navigator beside its planner server: what the
robot flies is planned (the planner's queries), handed to it, watched and kept right. The goal's
record moves along liftnav.goal_record's state machine and is saved (and published) on each change.

- **A new goal** replaces the one the robot is under way on (canceled: it brakes, and the new one is
  planned from where it comes to rest). Its first leg is planned at once; the reply holds the
  record after it: handed_over, exploring, or failed with the planner's reason.
- **Replanning.** Every new map version (looked at every `check_interval_s`) the planner checks the
  rest of the trajectory against it (keys.plan_check); when it comes closer than the robot radius
  to a surface, or a newer lift moved the target object by more than `target_moved_m`, the goal is
  replanned from the robot's state now (position and velocity: the planner carries on for the
  braking distance) and the record counts the replan and says why. A replan that fails brakes the
  robot and fails the goal with the planner's reason, but for `start_blocked`: a surface newly seen
  within the robot radius of it (a person come near, a ghost the map has not cleared yet) holds the
  robot, braked, and each newer map (or people's list) is tried again for `blocked_hold_s`. A
  target the lifter reports moved (its id kept, services/lifter/changes.py) is followed so; one it
  removed fails the goal `target_gone`.
- **Exploration.** A goal for a class the registry does not hold is `exploring`: legs go to the
  planner's next frontier (the robot looks around at each, then reports arrived), each viewpoint
  is kept so that no later frontier is looked for from there, and as soon as the lifter holds an
  instance of the class the goal is replanned to it. When no frontier is left, or the last
  `stalled_legs` looks added almost nothing, the goal fails `not_found`, with the volume explored.
- **Progress** from the robot (goal/progress) moves a goal on: handed_over -> executing (distance
  and time left) -> arrived; stopped without a cancel from here fails it.

The navigator makes no map check of its own: the planner owns the map (clearance, extent, start
and goal), and what it answers ok is verified to keep the robot radius.
"""

import logging
import queue
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from liftnav.goal_record import (
    ENDED,
    UNDER_WAY,
    GoalCancelRequest,
    GoalRecord,
    GoalReply,
    GoalState,
    NavigateRequest,
    Target,
    TrajectoryOut,
)
from liftnav.messages import (
    ArrayBlob,
    GoalProgress,
    ObjectInstance,
    PlanReply,
    PlanRequest,
    Trajectory,
    TrajectoryCheck,
    nav2_error_code,
)
from services.navigator.bus_client import NavigatorBus, QueryRefused, ServiceTimeout, ServiceUnavailable
from services.navigator.goal_store import GoalStore
from services.navigator.settings import MissionParams

log = logging.getLogger(__name__)


def best_instance(candidates: list[ObjectInstance], near_world_m: np.ndarray) -> ObjectInstance:
    """The best observed instance; among equals, the nearest."""
    return max(
        candidates,
        key=lambda o: (o.observations, -float(np.linalg.norm(np.asarray(o.centroid_world_m) - near_world_m))),
    )


@dataclass
class Mission:
    """What the navigator keeps of a goal under way, beside its record."""

    goal_id: str
    robot_id: str
    goal_mode: str  # approach | centroid (an object's, or a position's) | explore
    label: str | None = None  # exploring: the class looked for
    target: ObjectInstance | None = None  # an object goal's object, as last planned for
    position: np.ndarray | None = None  # a position goal's
    points_world_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # the leg flown
    passed: int = 0  # the leg's points the robot has passed
    map_version: int = -1  # the last map version checked
    people_ns: int | None = None  # the stamp of the people's list it was checked with
    registry_version: int = -1
    last_plan_s: float = 0.0
    last_progress_s: float = 0.0
    visited: list[tuple[float, float, float]] = field(default_factory=list)  # exploration's viewpoints
    explored_m3: list[float] = field(default_factory=list)  # the volume explored as each leg was planned
    needs_leg: bool = False  # exploring: at a frontier, looked around; the next leg is due
    flown: list[list[float]] = field(default_factory=list)
    target_gone: str | None = None  # the lifter removed the target: why the goal ends
    held_since_s: float | None = None  # a replan found its start blocked: held, braked, since (monotonic)
    held_why: str = ""  # the planner's sentence for it


def stalled(mission: Mission, params: MissionParams) -> str | None:
    """Why exploring should stop though frontiers are left: the last `stalled_legs` looks added
    almost nothing (None while they still add)."""
    history, legs = mission.explored_m3, params.stalled_legs
    if len(history) <= legs:
        return None
    gain_m3 = history[-1] - history[-1 - legs]
    if gain_m3 >= params.stalled_share * history[-1]:
        return None
    return (f"the last {legs} frontiers looked around at added {gain_m3:.2f} m3 to the {history[-1]:.1f} m3 explored "
            f"(less than {params.stalled_share:.0%}): what is left unknown is out of the camera's reach")  # fmt: skip


class Navigator:
    """observe_plan(planner, outcome, seconds) is told every plan's outcome (metrics)."""

    def __init__(self, bus: NavigatorBus, goals: GoalStore, params: MissionParams, *, plan_timeout_s: float,
                 observe_plan=lambda planner, outcome, seconds: None):  # fmt: skip
        self.bus, self.goals, self.params, self.plan_timeout_s = bus, goals, params, plan_timeout_s
        self.observe_plan = observe_plan
        self._missions: dict[str, Mission] = {}  # goal id -> mission, every goal under way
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

    # --- queries: a new goal, a cancel ------------------------------------------------------------

    def navigate(self, request: NavigateRequest) -> GoalReply:
        """Takes a new goal and plans its first leg (exploring for `explore_for`); the reply holds
        its record after it. A robot whose pose the navigator has not heard yet is refused
        (no_pose): a leg starts where the robot is."""
        if self.bus.position_of(request.robot_id) is None:
            return GoalReply(refusal="no_pose", message=f"the navigator has no pose of robot {request.robot_id!r} yet "
                             "(it may have just started); try again shortly")  # fmt: skip
        goal = self.goals.create(request.robot_id, request.query)
        mission = Mission(
            goal.goal_id,
            request.robot_id,
            request.goal_mode,
            label=request.explore_for,
            target=request.goal_object,
            position=None if request.position is None else np.asarray(request.position),
        )
        with self.robot_lock(request.robot_id):
            self._replace_under_way(request.robot_id, goal.goal_id)
            target = request.target or Target(
                object_id=None if request.goal_object is None else request.goal_object.id,
                label=request.explore_for if request.goal_object is None else request.goal_object.label,
                position=list(request.position or request.goal_object.centroid_world_m)
                if request.explore_for is None
                else None,
            )
            goal = self._save(goal, status=GoalState.PLANNING, target=target, resolution=request.resolution)
            try:  # a first leg starts at rest: the robot had none, or braked for this one
                goal = self._plan_leg(goal, mission, self._request(goal, mission, at_rest=True), why=None)
            except (ServiceUnavailable, QueryRefused):
                goal = self.goals.get(goal.goal_id)
        return GoalReply(record=goal)

    def cancel(self, request: GoalCancelRequest) -> GoalReply:
        """Cancels a goal that has not ended (the robot brakes where it is when it was under way)."""
        goal = self.goals.get(request.goal_id)
        if goal is None or goal.robot_id != request.robot_id:
            message = f"robot {request.robot_id!r} has no goal {request.goal_id!r}"
            return GoalReply(refusal="unknown_goal", message=message)
        with self.robot_lock(goal.robot_id):
            goal = self.goals.get(request.goal_id)
            if goal.status in ENDED:
                return GoalReply(
                    refusal="already_ended",
                    message=f"goal {goal.goal_id!r} is already {goal.status}; there is nothing to cancel",
                )
            self._forget(goal.goal_id)
            if goal.status in UNDER_WAY:
                self.bus.publish_cancel(goal.robot_id, goal.goal_id)
            goal = self._save(goal, status=GoalState.CANCELED, message=f"canceled after {goal.status}")
        return GoalReply(record=goal)

    def checked_versions(self, goal_id: str) -> tuple[int, int] | None:
        """(map version, registry version) a goal under way was last checked against, -1 before
        the first; None for a goal the navigator does not watch."""
        with self._lock:
            mission = self._missions.get(goal_id)
        return None if mission is None else (mission.map_version, mission.registry_version)

    def _replace_under_way(self, robot_id: str, new_goal_id: str) -> None:
        """Cancels the goals the robot is under way on (it brakes); when it said it flies one, waits
        until it is at rest: a trajectory starts at rest. (A goal only handed over, its robot silent
        since, is canceled without the wait: nothing says it moves.)"""
        flying = False
        for old in self.goals.for_robot(robot_id):
            if old.status in UNDER_WAY:
                self._forget(old.goal_id)
                self.bus.publish_cancel(robot_id, old.goal_id)
                self._save(old, status=GoalState.CANCELED, message=f"replaced by goal {new_goal_id}")
                flying |= old.status in (GoalState.EXECUTING, GoalState.EXPLORING)
        if flying and not self.bus.wait_at_rest(robot_id, timeout_s=self.params.brake_wait_s):
            log.warning("robot %s did not come to rest within %.0f s of its goal's cancel; planning goal %s from its "
                        "last pose", robot_id, self.params.brake_wait_s, new_goal_id)  # fmt: skip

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
                    next_check = time.monotonic() + self.params.check_interval_s
                    with self._lock:
                        missions = list(self._missions.values())
                    for mission in missions:
                        self._check(mission)
            except Exception:  # a bug must not stop every goal's watch
                log.exception("the navigator failed on a goal; it goes on with the others")

    def _on_progress(self, progress: GoalProgress) -> None:
        with self.robot_lock(progress.robot_id):  # a new goal or a cancel may be ending this one
            self._record_progress(progress)

    def _record_progress(self, progress: GoalProgress) -> None:
        goal = self.goals.get(progress.goal_id)
        if goal is None or goal.robot_id != progress.robot_id or goal.status not in UNDER_WAY:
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
            spacing = self.params.flown_spacing_m
            if not mission.flown or np.linalg.norm(np.subtract(position, mission.flown[-1])) >= spacing:
                mission.flown.append([round(v, 3) for v in position])
            update["flown_path"] = mission.flown
        exploring = goal.status == GoalState.EXPLORING
        if progress.state == "executing":
            update["status"] = GoalState.EXPLORING if exploring else GoalState.EXECUTING
        elif progress.state == "arrived" and exploring and mission is not None:
            mission.visited.append(tuple(progress.position_world_m))
            mission.points_world_m, mission.needs_leg = np.zeros((0, 3)), True  # the next check plans it
            update["frontiers_visited"] = len(mission.visited)
        elif progress.state == "arrived":
            if goal.status == GoalState.HANDED_OVER:  # no executing heard: it flew a short leg at once
                goal = self._save(goal, status=GoalState.EXECUTING)
            position = [round(v, 3) for v in progress.position_world_m]
            update |= {"status": GoalState.ARRIVED, "message": f"arrived at {position}, at rest"}
            self._forget(goal.goal_id)
        elif mission is not None and mission.held_since_s is not None:
            pass  # braked from here while its start is blocked: it holds
        else:  # stopped without a cancel from here: the robot gave up
            update |= {"status": GoalState.FAILED, "reason": "stopped", "message": "the robot stopped short of the "
                       "goal", "nav2_error_code": nav2_error_code("stopped")}  # fmt: skip
            self._forget(goal.goal_id)
        self._save(goal, **update)

    def _check(self, mission: Mission) -> None:
        """Replans a mission whose trajectory the map or the registry overtook."""
        goal = self.goals.get(mission.goal_id)
        if goal is None or goal.status not in UNDER_WAY:
            self._forget(mission.goal_id)
            return
        silent = not mission.needs_leg and time.monotonic() - mission.last_progress_s > self.params.silent_robot_s
        if goal.status == GoalState.EXPLORING and silent:
            self._fail(goal, "robot_silent", f"robot {mission.robot_id} reported no progress on its trajectory for "
                       f"{self.params.silent_robot_s:.0f} s: exploring needs a robot that flies its trajectories and "
                       "publishes goal/progress (liftnav sim robot does)", brake=False)  # fmt: skip
            return
        if time.monotonic() - mission.last_plan_s < self.params.min_replan_interval_s:
            return
        why = self._registry_change(mission) or self._map_change(mission) or self._held_retry(mission)
        if mission.target_gone is not None:
            self._fail(goal, "target_gone", mission.target_gone)
            return
        if why is None:
            if mission.needs_leg:
                self._next_frontier(mission)
            return
        with self.robot_lock(mission.robot_id):
            goal = self.goals.get(mission.goal_id)
            if goal is None or goal.status not in UNDER_WAY or not self._watched(mission.goal_id):
                return  # canceled or replaced meanwhile
            if goal.replans >= self.params.max_replans:
                self._fail(goal, "replan_limit", f"replanned {goal.replans} times; the last reason: {why}")
                return
            log.info("goal %s of %s: replanning, %s", goal.goal_id, goal.robot_id, why)
            try:
                self._plan_leg(goal, mission, self._request(goal, mission), why=why)
            except (ServiceUnavailable, QueryRefused):
                pass  # the record says so, the robot was braked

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
            mission.target = best_instance(candidates, self.bus.position_of(mission.robot_id))
            return f"found a {mission.label} (object {mission.target.id}) while exploring"
        if mission.target is None:
            return None
        newer = next((o for o in registry.objects if o.id == mission.target.id), None)
        if newer is None:
            target, robot = mission.target, mission.robot_id
            mission.target_gone = (
                f"the {target.label} (object {target.id}) is no longer in {robot}'s registry: the lifter "
                f"removed it (GET /v1/robots/{robot}/objects/{target.id}/history says why)"
            )
            return None
        moved_m = float(np.linalg.norm(np.subtract(newer.centroid_world_m, mission.target.centroid_world_m)))
        if moved_m <= self.params.target_moved_m:
            return None
        mission.target = newer
        return f"the {newer.label} (object {newer.id}) moved {moved_m:.2f} m in a newer lift"

    def _map_change(self, mission: Mission) -> str | None:
        """Why a new map version asks for a new plan: the planner finds the trajectory ahead too
        close to a surface in it."""
        version, people_ns = self.bus.map_version(mission.robot_id), self.bus.people_stamp_ns(mission.robot_id)
        moved = people_ns != mission.people_ns  # people about moved: the planner checks with them where they are
        if version is None or (version == mission.map_version and not moved) or len(mission.points_world_m) < 2:
            return None
        mission.people_ns = people_ns
        position = self.bus.position_of(mission.robot_id)
        ahead = mission.points_world_m[mission.passed :]
        if position is None or len(ahead) < 2:
            mission.map_version = version
            return None
        window = ahead[: self.params.passed_window]  # the robot is somewhere on the next seconds of its leg
        mission.passed += int(np.argmin(np.linalg.norm(window - position, axis=1)))
        remaining = np.vstack([position, mission.points_world_m[mission.passed :]])
        check = TrajectoryCheck(
            robot_id=mission.robot_id, request_id=mission.goal_id, points_world_m=ArrayBlob.from_array(remaining)
        )
        try:
            reply = self.bus.check(check)
        except (ServiceUnavailable, QueryRefused) as exc:
            log.warning("goal %s: the planner did not check its trajectory (%s); trying again", mission.goal_id, exc)
            return None
        if reply.map_version >= 0:  # what the planner checked against: behind the newest, it is checked again
            mission.map_version = reply.map_version
        if reply.keeps_radius is not False:
            return None
        where = np.round(reply.closest_world_m, 2).tolist()
        return (f"the trajectory ahead comes {reply.min_clearance_m:.3f} m from a surface at {where} in map version "
                f"{reply.map_version} (or a person seen there), closer than the robot radius "
                f"{reply.robot_radius_m} m")  # fmt: skip

    def _held_retry(self, mission: Mission) -> str | None:
        """Why a robot held at a blocked start is planned for again: a newer map or people's list
        than its last try, or its hold is over (the last try, which fails the goal if it still is)."""
        if mission.held_since_s is None:
            return None
        version, people_ns = self.bus.map_version(mission.robot_id), self.bus.people_stamp_ns(mission.robot_id)
        held_s = time.monotonic() - mission.held_since_s
        if version == mission.map_version and people_ns == mission.people_ns and held_s < self.params.blocked_hold_s:
            return None
        mission.map_version, mission.people_ns = version if version is not None else -1, people_ns
        return f"held {held_s:.1f} s at a blocked start ({mission.held_why}); a newer map may have cleared it"

    def _hold(self, goal: GoalRecord, mission: Mission, reply: PlanReply, update: dict) -> GoalRecord | None:
        """A replan under way that found the start blocked: the robot brakes (the first time) and
        holds, the goal kept under way with the replan's `update` (not its failure), while
        blocked_hold_s lasts (None once it is over)."""
        now_s = time.monotonic()
        if mission.held_since_s is not None and now_s - mission.held_since_s >= self.params.blocked_hold_s:
            return None
        if mission.held_since_s is None:
            mission.held_since_s = now_s
            self.bus.publish_cancel(goal.robot_id, goal.goal_id)
            log.info("goal %s of %s: holding, %s; trying again on newer maps for %.0f s", goal.goal_id,
                     goal.robot_id, reply.message, self.params.blocked_hold_s)  # fmt: skip
        mission.held_why, mission.points_world_m, mission.passed = reply.message, np.zeros((0, 3)), 0
        kept = {k: v for k, v in update.items() if k not in ("status", "reason", "nav2_error_code")}
        return self._save(goal, **kept | {"message": f"holding: {reply.message}"})

    def _next_frontier(self, mission: Mission) -> None:
        with self.robot_lock(mission.robot_id):
            goal = self.goals.get(mission.goal_id)
            if goal is None or goal.status != GoalState.EXPLORING or not self._watched(mission.goal_id):
                return
            why_stop = stalled(mission, self.params)
            if why_stop is not None:
                self._fail(goal, "not_found", f"no {mission.label} was found: {why_stop}; "
                           f"{len(mission.visited)} frontiers were looked around at", brake=False)  # fmt: skip
                return
            explored_m3 = mission.explored_m3[-1] if mission.explored_m3 else 0.0
            log.info("goal %s of %s: exploring, frontier %d looked around at, %.1f m3 explored", goal.goal_id,
                     goal.robot_id, len(mission.visited), explored_m3)  # fmt: skip
            try:
                self._plan_leg(goal, mission, self._request(goal, mission), why=None)
            except (ServiceUnavailable, QueryRefused):
                pass  # the record says so

    # --- planning a leg -------------------------------------------------------------------------

    def explore_band_world_m(self, robot_id: str) -> tuple[float, float]:
        """The heights exploring looks in: `explore_band_m` around the robot's mean height."""
        height, band = self.bus.mean_height_m(robot_id), self.params.explore_band_m
        return (height - band, height + band)

    def _request(self, goal: GoalRecord, mission: Mission, *, at_rest: bool = False) -> PlanRequest:
        """The plan request for the mission's next leg, from the robot's state now (its position
        only, `at_rest`)."""
        start, velocity, stamp_ns = self.bus.state_of(mission.robot_id)
        velocity = None if at_rest else velocity
        common = dict(
            robot_id=mission.robot_id,
            request_id=goal.goal_id,
            start_world_m=tuple(start),
            start_velocity_world_mps=None if velocity is None else tuple(velocity),
            start_stamp_ns=stamp_ns,
            timeout_s=self.plan_timeout_s,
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

    def _plan_leg(self, goal: GoalRecord, mission: Mission, request: PlanRequest, *, why: str | None) -> GoalRecord:
        """Plans a leg, hands it to the robot when the planner found one, records the outcome in
        the goal's record (a replan counts with its reason `why`); the record after it. Raises
        ServiceUnavailable / QueryRefused as bus.plan does, the goal failed first."""
        exploring = request.goal_mode == "explore"
        under_way = why is not None or mission.needs_leg  # the robot flies (or holds at) an older leg
        mission.last_plan_s = time.monotonic()
        try:
            reply = self.bus.plan(request)
        except ServiceUnavailable as exc:  # down, or on the bus and too slow (ServiceTimeout)
            reason = "timeout" if isinstance(exc, ServiceTimeout) else "planner_unavailable"
            self._fail(goal, reason, f"{'the replan (' + why + ') failed: ' if why else ''}{exc}", brake=under_way)
            raise
        except QueryRefused as exc:  # the planner refused the request built here: versions disagree
            self._fail(goal, "planner_refused", str(exc), brake=under_way)
            raise
        if reply.reason == "busy":  # back-pressure: a first plan is refused, not failed; a later one tries again
            if not under_way:
                return self._fail(goal, "busy", reply.message, brake=False)
            return goal
        outcome = "succeeded" if reply.ok else str(reply.reason)
        self.observe_plan(reply.planner, outcome, reply.planning_time_ms / 1000)
        update = self._reply_fields(reply)
        if why is not None:
            update |= {"replans": goal.replans + 1, "replan_reasons": (goal.replan_reasons + [why])[-10:]}
        if exploring:
            update |= self._exploration_fields(reply, mission)
        if mission.target is not None:  # found while exploring, or moved
            update["target"] = Target(
                object_id=mission.target.id, label=mission.target.label, position=list(mission.target.centroid_world_m)
            )
        if not reply.ok and under_way and reply.reason == "start_blocked":
            held = self._hold(goal, mission, reply, update)
            if held is not None:
                return held
            update["message"] = f"{reply.message}, for the {self.params.blocked_hold_s:.0f} s the robot held"
        if not reply.ok:
            self._forget(goal.goal_id)
            if under_way:
                self.bus.publish_cancel(goal.robot_id, goal.goal_id)
            return self._save(goal, **update)
        points, times = reply.points_world_m.to_array(), reply.times_s.to_array()
        mission.points_world_m, mission.passed, mission.held_since_s = points, 0, None
        mission.last_progress_s, mission.needs_leg = time.monotonic(), False
        flying = goal.status == GoalState.EXECUTING
        status = GoalState.EXPLORING if exploring else (GoalState.EXECUTING if flying else GoalState.HANDED_OVER)
        update |= {
            "status": status,
            "goal_position": list(reply.goal_world_m),
            "trajectory": TrajectoryOut(points=points.tolist(), times_s=times.tolist()),
        }
        with self._lock:
            self._missions[goal.goal_id] = mission
        goal = self._save(goal, **update)
        self.bus.publish_trajectory(
            Trajectory(
                robot_id=goal.robot_id,
                goal_id=goal.goal_id,
                planner=reply.planner,
                points_world_m=ArrayBlob.from_array(points),
                times_s=ArrayBlob.from_array(times),
                start_stamp_ns=None if request.start_velocity_world_mps is None else request.start_stamp_ns,
                look_around_at_end=exploring,
            )
        )
        return goal

    @staticmethod
    def _reply_fields(reply: PlanReply) -> dict:
        update = {
            "planner": reply.planner,
            "fallback_reason": reply.fallback_reason,
            "planning_time_ms": reply.planning_time_ms,
            "message": reply.message,
            "min_clearance_m": reply.min_clearance_m,
            "verified": reply.verified if reply.ok else None,
            "nav2_error_code": reply.nav2_error_code,
        }
        if not reply.ok:
            update |= {"status": GoalState.FAILED, "reason": reply.reason}
        return update

    @staticmethod
    def _exploration_fields(reply: PlanReply, mission: Mission) -> dict:
        update: dict = {"frontiers_visited": len(mission.visited)}
        if reply.explored_m3 is not None:
            update["explored_m3"] = round(reply.explored_m3, 2)
            mission.explored_m3.append(reply.explored_m3)
        if reply.frontiers_world_m is not None:
            update["frontiers"] = np.round(reply.frontiers_world_m.to_array(), 3).tolist()
        if reply.reason == "no_frontier":
            update |= {
                "status": GoalState.FAILED,
                "reason": "not_found",
                "frontiers": [],
                "message": f"no {mission.label} was found: {reply.message}; {len(mission.visited)} frontiers "
                "were looked around at",
                "nav2_error_code": nav2_error_code("not_found"),
            }
        return update

    # --- records --------------------------------------------------------------------------------

    def _save(self, goal: GoalRecord, **update) -> GoalRecord:
        """The goal's newest record with `update` (a legal transition), saved and published."""
        current = self.goals.get(goal.goal_id) or goal
        changed = current.changed(**update)
        self.goals.save(changed)
        return changed

    def _watched(self, goal_id: str) -> bool:
        with self._lock:
            return goal_id in self._missions

    def _forget(self, goal_id: str) -> None:
        with self._lock:
            self._missions.pop(goal_id, None)

    def _fail(self, goal: GoalRecord, reason: str, message: str, *, brake: bool = True) -> GoalRecord:
        self._forget(goal.goal_id)
        if brake:
            self.bus.publish_cancel(goal.robot_id, goal.goal_id)
        nav2 = nav2_error_code(reason)
        return self._save(goal, status=GoalState.FAILED, reason=reason, message=message, nav2_error_code=nav2)
