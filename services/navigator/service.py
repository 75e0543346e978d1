"""Navigator bus wiring: new goals and cancels answered (keys.navigate, keys.navigate_cancel, on a
few worker threads: a first leg is planned before the reply), the goal records answered
(keys.goals) and published on every change (keys.goal_state); poses, registries, map versions and
the robots' progress followed for every robot."""

import json
import logging
from concurrent.futures import ThreadPoolExecutor

import zenoh

from liftnav import keys
from liftnav.bus import declare_presence, declare_status, decode_or_drop
from liftnav.goal_record import UNDER_WAY, GoalCancelRequest, GoalRecords, GoalReply, NavigateRequest
from services.navigator.bus_client import NavigatorBus
from services.navigator.goal_store import GoalStore, GoalStoreError
from services.navigator.navigator import Navigator
from services.navigator.settings import NavigatorSettings

log = logging.getLogger(__name__)


class NavigatorService:
    def __init__(self, settings: NavigatorSettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session
        self.bus: NavigatorBus | None = None
        self.goals: GoalStore | None = None
        self.navigator: Navigator | None = None
        self.refused = {"invalid_request": 0, "storage_error": 0}

    def run(self, stop) -> None:
        settings = self.settings
        self.bus = bus = NavigatorBus(
            self.session, plan_timeout_s=settings.plan_timeout_s, check_timeout_s=settings.check_timeout_s
        )
        self.goals = GoalStore(max_goals=settings.max_goals, path=settings.goals_path, on_change=bus.publish_record)
        self.navigator = Navigator(bus, self.goals, settings.mission, plan_timeout_s=settings.plan_timeout_s)
        bus.on_progress = self.navigator.on_progress
        for goal in self.goals.interrupted:  # its robot may still fly it, with nobody watching: brake it
            log.warning("goal %s of %s was %s when the navigator stopped: failed, and its robot told to brake",
                        goal.goal_id, goal.robot_id, goal.status)  # fmt: skip
            bus.publish_cancel(goal.robot_id, goal.goal_id)
        workers = ThreadPoolExecutor(max_workers=settings.workers, thread_name_prefix="navigate")
        any_robot = keys.ANY_ROBOT
        queryable = self.session.declare_queryable
        declared = [
            queryable(keys.navigate(any_robot), lambda query: workers.submit(self._on_navigate, query)),
            queryable(keys.navigate_cancel(any_robot), lambda query: workers.submit(self._on_cancel, query)),
            queryable(keys.goals(any_robot), self._on_goals),
            declare_status(self.session, "navigator", self.status),
        ]
        declared.append(declare_presence(self.session, "navigator"))  # present once every queryable is declared
        log.info("navigator ready for every robot (records %s)", settings.goals_path or "in memory")
        try:
            stop.wait()
        finally:
            for entity in declared:
                entity.undeclare()
            workers.shutdown(wait=True, cancel_futures=True)
            self.navigator.close()
            bus.close()
            self.goals.close()

    def status(self) -> dict:
        goals, bus = self.goals, self.bus
        under_way = {}
        for robot in bus.robots():
            under_way[robot] = sum(1 for g in goals.for_robot(robot) if g.status in UNDER_WAY)
        return {
            "robot_id": "*",
            "device": "CPU",
            "goals_under_way": under_way,
            "goal_store_set_aside": str(goals.set_aside) if goals.set_aside else None,
            "goal_store_write_error": goals.writes.error,
            "goal_store_write_failures": goals.writes.failures,
            "queries_refused": dict(self.refused),
            **bus.counters.as_dict(),
        }

    def _answer(self, query: zenoh.Query, message_type, handle) -> None:
        """Decodes the query's message, answers handle(message)'s GoalReply; a malformed query is
        answered with an error sentence, a goal store that cannot write with storage_error."""
        key = str(query.key_expr)
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            request = decode_or_drop(payload, message_type, key, self.bus.counters)
            if request is None:
                self.refused["invalid_request"] += 1
                query.reply_err(f"not a valid {message_type.SCHEMA} message (the navigator's log says why)")
                return
            try:
                reply = handle(request)
            except GoalStoreError as exc:
                self.refused["storage_error"] += 1
                reply = GoalReply(refusal="storage_error", message=str(exc))
            query.reply(key, reply.encode())
        except Exception as exc:  # a bug must not leave the caller waiting for its timeout
            log.exception("the navigator failed on a query on %s", key)
            query.reply_err(f"the navigator failed on this query ({type(exc).__name__}); its log has the traceback")
        finally:
            query.drop()

    def _on_navigate(self, query: zenoh.Query) -> None:
        self._answer(query, NavigateRequest, self.navigator.navigate)

    def _on_cancel(self, query: zenoh.Query) -> None:
        self._answer(query, GoalCancelRequest, self.navigator.cancel)

    def _on_goals(self, query: zenoh.Query) -> None:
        """The robot's records, oldest first; `?goal_id=` for one."""
        key = str(query.key_expr)
        try:
            robot_id = keys.robot_of(key)
            goal_id = query.parameters.get("goal_id")
            records = self.goals.for_robot(robot_id)
            if goal_id is not None:
                records = [g for g in records if g.goal_id == goal_id]
            query.reply(key, GoalRecords(robot_id=robot_id, goals=records).encode())
        except Exception as exc:
            log.exception("the navigator failed to answer %s", key)
            query.reply_err(json.dumps({"error": type(exc).__name__}))
        finally:
            query.drop()
