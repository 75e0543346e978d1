"""Planner bus wiring: map slices in (every robot); plan queries answered with PlanReply,
a trajectory or a reason code with a sentence."""

import logging
import time

import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, Inbox, declare_presence, declare_status, decode_or_drop, subscribe
from liftnav.map_follower import MapFollower
from liftnav.messages import (
    MapMoving,
    MapSlices,
    MessageError,
    ObjectInstance,
    ObjectList,
    PeopleSeen,
    PlanReply,
    PlanRequest,
    TrajectoryCheck,
)
from liftnav.service_runtime import handle_safely
from services.planner import planning
from services.planner.adam import configure_torch
from services.planner.grid import GridParams, InflatedGrid
from services.planner.people import PeopleAround, covering, with_people
from services.planner.profiles import profile_named
from services.planner.replies import answer
from services.planner.settings import PlannerSettings
from services.planner.trajectory_check import check_trajectory

log = logging.getLogger(__name__)

# a start_blocked plan on a map that has not yet fused the pose planned from waits this long for one
# that has: the mapper clears the robot's body at the poses it fuses, and beside other work on two
# cores it publishes seconds behind the frames
MAP_CATCH_UP_S = 8.0
MOVING_WAIT_S = 20.0  # a plan waits this long (and half the request's time at most) for a map announced moving


class PlannerService:
    def __init__(self, settings: PlannerSettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session
        self._params: dict[str, planning.PlannerParams] = {}  # per robot, from its description
        self.params = self.params_for("*")  # the profile's, for what is not one robot's
        self.counters = BusCounters()
        self.inbox = Inbox({"query": settings.max_queued_queries})
        self.maps = MapFollower(session, self.counters)
        self.objects: dict[str, dict[int, ObjectInstance]] = {}
        self._grids: dict[str, tuple[tuple, tuple[int, InflatedGrid]]] = {}  # robot -> (map and people, grid)
        self.people = PeopleAround()
        self._moving: dict[str, tuple[int, float]] = {}  # robot -> (the version about to move, since: monotonic)

    def run(self, stop) -> None:
        if getattr(profile_named(self.params.profile), "method", None) == "adam":
            configure_torch(self.settings.torch_threads)  # once, at start (see spline_optimizer); torch
            # is imported only for the profile that uses it: its import is most of a start's CPU
        planning.warm_up([self.params.profile])
        robots = self.settings.robot_keys()
        declared = []
        for robot in robots:  # '*', or this planner's shard of the fleet
            declared += [
                subscribe(self.session, keys.map_slices(robot), MapSlices, self.maps.on_slices, self.counters),
                subscribe(self.session, keys.objects(robot), ObjectList, self._on_objects, self.counters),
                subscribe(self.session, keys.people(robot), PeopleSeen, self.people.on_people, self.counters),
                subscribe(self.session, keys.map_moving(robot), MapMoving, self._on_map_moving, self.counters),
                self.session.declare_queryable(keys.plan(robot), self._on_query_arrival),
                self.session.declare_queryable(keys.plan_check(robot), self._on_check),
            ]
        # present (the launcher's "ready") only once every plan queryable is declared
        declared += [declare_presence(self.session, "planner"), declare_status(self.session, "planner", self.status)]
        for robot in robots:
            self.maps.fetch_full(robot)  # a late joiner plans at once
        log.info("planner (%s) ready for robots %s", self.params.profile, ", ".join(robots))
        try:
            while not stop.is_set():
                self.maps.fetch_pending()
                item = self.inbox.get(timeout_s=0.1)
                if item is not None:
                    handle_safely(self._on_query, item[1], what="a plan query")
                else:
                    self._prepare_grids()
        finally:
            for entity in declared:
                entity.undeclare()

    def params_for(self, robot_id: str) -> planning.PlannerParams:
        """The planner's parameters for one robot: its description's radius and limits."""
        if robot_id in self._params:
            return self._params[robot_id]
        robot, settings = self.settings.robot.description_for(robot_id), self.settings
        params = planning.PlannerParams(
            grid=GridParams(robot_radius_m=robot.radius_m, inflation_factor=settings.inflation_factor),
            max_projection_m=settings.max_projection_m,
            approach_max_m=settings.approach_max_m,
            output_spacing_m=settings.output_spacing_m,
            v_max_mps=robot.v_max_mps,
            a_max_mps2=robot.a_max_mps2,
            profile=settings.profile,
        )
        if robot_id != "*":
            self._params[robot_id] = params
        return params

    def _on_query_arrival(self, query: zenoh.Query) -> None:
        """On Zenoh's thread: queue the query, or answer `busy` at once when the queue is full
        (explicit back-pressure: a caller is never left waiting for a reply that will not come)."""
        if self.inbox.offer("query", query):
            return
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            request_id = PlanRequest.decode(payload).request_id
        except MessageError:
            request_id = "?"
        busy = PlanReply(
            request_id=request_id,
            ok=False,
            reason="busy",
            planner=self.params.profile,
            message=f"the planner has {self.settings.max_queued_queries} queries waiting; try again shortly",
        )
        query.reply(str(query.key_expr), busy.encode())
        query.drop()

    def status(self) -> dict:
        return {
            "robot_id": self.settings.robots,
            "device": "CPU",
            "profile": self.params.profile,
            "maps": {robot: self.maps.held(robot).version for robot in self.maps.robots()},
            "maps_moving": {robot: version for robot, (version, _) in dict(self._moving).items()},
            "robot_descriptions": {r: self.settings.robot.description_for(r).model_dump() for r in self.maps.robots()},
            "objects": {robot: len(objects) for robot, objects in self.objects.items()},
            "queries_refused_busy": self.inbox.dropped["query"],
            **self.counters.as_dict(),
        }

    def _on_map_moving(self, _key: str, message: MapMoving) -> None:
        self._moving[message.robot_id] = (message.from_version, time.monotonic())

    def _wait_for_moved_map(self, request: PlanRequest) -> float:
        """A robot whose map was announced moving (MapMoving: the mapper fuses it again at
        corrected poses) is planned for on the moved map, not on the one about to move: the plan
        waits for a newer version than the one announced, MOVING_WAIT_S and half the request's
        time at most (then plans on the map held, and says so). The seconds it waited."""
        moving = self._moving.get(request.robot_id)
        if moving is None:
            return 0.0
        from_version, since_s = moving
        started = time.monotonic()
        until_s = min(since_s + MOVING_WAIT_S, started + request.timeout_s / 2)
        while True:
            held = self.maps.held(request.robot_id)
            if held is not None and held.version > from_version:
                self._moving.pop(request.robot_id, None)
                return time.monotonic() - started
            if time.monotonic() >= until_s:
                break
            self.maps.fetch_pending()
            time.sleep(0.02)
        log.warning("request %s: the map of %s announced moving from version %d %.1f s ago has not come; planned on "
                    "version %s", request.request_id, request.robot_id, from_version, time.monotonic() - since_s,
                    None if held is None else held.version)  # fmt: skip
        return time.monotonic() - started

    def _on_objects(self, _key: str, message: ObjectList) -> None:
        self.objects[message.robot_id] = {o.id: o for o in message.objects}

    def _prepare_grids(self) -> None:
        """While idle: the inflated grid of every new map version, its connected regions, the
        search's work arrays, its coarse grid and, a landmark an idle tick, the coarse search's
        landmarks (grid.prepare), so that queries do not pay for them nor wait long for them."""
        for robot_id in self.maps.robots():
            mapped = self._mapped(robot_id)
            if mapped is not None:
                mapped[1].prepare(profile_named(self.params.profile).corridor_factor)

    def _mapped(self, robot_id: str, start_world_m=None) -> tuple[int, InflatedGrid] | None:
        """(map version, its inflated grid) of the robot's current map with the people seen about
        it (people.py), built once per version and people's list; where a person's reach would come
        within the robot's radius of the start, one for that start (people.with_people, robot_at)."""
        robot_map = self.maps.get(robot_id)
        if robot_map is None:
            return None
        seen = self.people.seen(robot_id)
        radius_m = self.params_for(robot_id).grid.robot_radius_m
        if seen is not None and start_world_m is not None and covering(seen, start_world_m, radius_m):
            beside_robot = with_people(robot_map, seen, robot_at=(start_world_m, radius_m))
            return robot_map.version, self._inflated(robot_id, beside_robot)
        key = (robot_map.version, None if seen is None else seen.stamp_ns)
        cached = self._grids.get(robot_id)
        if cached is None or cached[0] != key:
            planned_on = robot_map if seen is None else with_people(robot_map, seen)
            cached = (key, (robot_map.version, self._inflated(robot_id, planned_on)))
            self._grids[robot_id] = cached
        return cached[1]

    def _inflated(self, robot_id: str, planned_on) -> InflatedGrid:
        return InflatedGrid(planned_on.states, planned_on.distance_m, planned_on.origin_world_m,
                            planned_on.cell_size_m, self.params_for(robot_id).grid)  # fmt: skip

    def _on_query(self, query: zenoh.Query) -> None:
        key = str(query.key_expr)
        payload = query.payload.to_bytes() if query.payload is not None else b""
        request = decode_or_drop(payload, PlanRequest, key, self.counters)
        if request is None:
            reply = PlanReply(
                request_id="?",
                ok=False,
                reason="invalid_request",
                planner=self.params.profile,
                message=f"the request is not a valid {PlanRequest.SCHEMA} message (the planner's log says why)",
            )
        else:
            try:
                reply = self._plan(request)
            except Exception as exc:  # a bug must not leave the caller waiting for its timeout
                log.exception("planning request %s for %s failed", request.request_id, request.robot_id)
                reply = PlanReply(
                    request_id=request.request_id,
                    ok=False,
                    reason="internal_error",
                    planner=self.params.profile,
                    message=f"the planner failed on this request ({type(exc).__name__}: {exc}); "
                    "its log has the traceback",
                )
        query.reply(key, reply.encode())
        query.drop()

    def _on_check(self, query: zenoh.Query) -> None:
        """On Zenoh's thread (a check samples the field along one trajectory: milliseconds, and it
        never waits behind a plan), on the map held: no query to the mapper from a bus callback
        (the run loop fetches what is missing; until then the check says there is no map)."""
        key = str(query.key_expr)
        payload = query.payload.to_bytes() if query.payload is not None else b""
        request = decode_or_drop(payload, TrajectoryCheck, key, self.counters)
        try:
            if request is None:
                query.reply_err("the request is not a valid liftnav.TrajectoryCheck/1 message")
                return
            try:
                held, seen = self.maps.held(request.robot_id), self.people.seen(request.robot_id)
                radius_m = self.params_for(request.robot_id).grid.robot_radius_m
                points = request.points_world_m.to_array()
                robot_at = (points[0], radius_m) if len(points) else None  # where the trajectory ahead starts
                checked_on = held if held is None or seen is None else with_people(held, seen, robot_at=robot_at)
                reply = check_trajectory(request, checked_on, radius_m)
            except Exception as exc:  # a bug must not leave the caller waiting for its timeout
                log.exception("checking trajectory %s of %s failed", request.request_id, request.robot_id)
                query.reply_err(f"the planner failed on this check ({type(exc).__name__}); its log has the traceback")
                return
            query.reply(key, reply.encode())
        finally:
            query.drop()

    def _plan(self, request: PlanRequest) -> PlanReply:
        waited_s = self._wait_for_moved_map(request)
        started = time.monotonic()
        deadline = started + min(request.timeout_s - waited_s, self.settings.max_planning_s)
        reply = self._answer(request, started, deadline)
        # the wait leaves the request's time for planning again as long as the first try took
        took_s = time.monotonic() - started
        wait_until = min(time.monotonic() + MAP_CATCH_UP_S, started + request.timeout_s - 2 * took_s)
        if reply.reason == "start_blocked" and self._map_caught_up(request, wait_until):
            log.info("request %s: start_blocked on a map that had not fused the pose planned from (the body not yet "
                     "cleared there); planned again on the map that caught up", request.request_id)  # fmt: skip
            reply = self._answer(request, time.monotonic(), time.monotonic() + self.settings.max_planning_s)
        return reply

    def _answer(self, request: PlanRequest, started: float, deadline: float) -> PlanReply:
        return answer(
            request,
            self._mapped(request.robot_id, request.start_world_m),
            self.objects.get(request.robot_id, {}),
            self.params_for(request.robot_id),
            started_s=started,
            deadline_s=deadline,
        )

    def _map_caught_up(self, request: PlanRequest, until_s: float) -> bool:
        """Whether the map had not fused the pose the start is from (request.start_stamp_ns) and
        one that has came before until_s (time.monotonic)."""
        stamp_ns, robot = request.start_stamp_ns, request.robot_id
        through_ns = self.maps.frames_through_ns(robot)
        if stamp_ns is None or through_ns is None or through_ns >= stamp_ns:
            return False
        while time.monotonic() < until_s:
            self.maps.fetch_pending()
            if (self.maps.frames_through_ns(robot) or 0) >= stamp_ns:
                return True
            time.sleep(0.05)
        return False
