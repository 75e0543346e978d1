"""Goals asked on the bus (`<robot>/goals/ask`: GoalAsk -> GoalAskReply), resolved and handed to
the navigator exactly as REST's POST /v1/robots/{robot}/goals does (goals.start_goal): the ROS 2
bridge's NavigateToObject action asks here, so its goals show on the dashboard and in GET goals.
The reply carries the HTTP status REST would answer and its sentence; a request that does not
decode is answered with an error reply, logged and counted."""

import logging
from concurrent.futures import ThreadPoolExecutor

import zenoh
from fastapi import HTTPException
from pydantic import ValidationError

from liftnav import keys
from liftnav.bus import BusCounters
from liftnav.bus_queries import ServiceUnavailable
from liftnav.goal_record import GoalAsk, GoalAskReply
from services.gateway.app import unavailable_answer
from services.gateway.bus_client import GatewayBus
from services.gateway.class_matcher import ClassMatcher
from services.gateway.goals import start_goal
from services.gateway.schemas import GoalCreate

log = logging.getLogger(__name__)
WORKERS = 2  # a goal's first leg is planned while the query waits: not on Zenoh's callback thread


class GoalAsks:
    def __init__(self, session: zenoh.Session, bus: GatewayBus, matcher: ClassMatcher, counters: BusCounters) -> None:
        self.bus, self.matcher, self.counters = bus, matcher, counters
        self._workers = ThreadPoolExecutor(WORKERS, thread_name_prefix="goal-ask")
        self._queryable = session.declare_queryable(keys.goal_ask(keys.ANY_ROBOT), self._on_query)

    def close(self) -> None:
        self._queryable.undeclare()
        self._workers.shutdown(wait=True, cancel_futures=True)

    def _on_query(self, query: zenoh.Query) -> None:
        key = str(query.key_expr)
        try:
            ask = GoalAsk.decode(query.payload.to_bytes() if query.payload is not None else b"")
            body = GoalCreate(query=ask.query, object_id=ask.object_id, position=ask.position, goal_mode=ask.goal_mode)
        except (ValueError, ValidationError) as exc:
            self.counters.count("dropped", key)
            log.warning("a goal ask on %s does not decode (%s); answered with the error and dropped", key, exc)
            query.reply_err(f"the goal ask does not decode: {exc}")
            return
        self._workers.submit(self._answer, query, ask, body)

    def _answer(self, query: zenoh.Query, ask: GoalAsk, body: GoalCreate) -> None:
        try:
            reply = GoalAskReply(status_code=201, record=start_goal(ask.robot_id, body, self.bus, self.matcher))
        except HTTPException as exc:
            detail = exc.detail if isinstance(exc.detail, str) else exc.detail.get("message", str(exc.detail))
            reply = GoalAskReply(status_code=exc.status_code, message=detail)
        except ServiceUnavailable as exc:  # as REST answers it
            status_code, detail = unavailable_answer(exc)
            reply = GoalAskReply(status_code=status_code, message=detail)
        except Exception as exc:  # never a silent end of the asker's wait
            log.exception("a goal ask from %s failed", ask.origin or "the bus")
            reply = GoalAskReply(
                status_code=500, message=f"the gateway failed on the goal: {type(exc).__name__}: {exc}"
            )
        log.info(
            "goal ask from %s for %s (%s): %d%s",
            ask.origin or "the bus",
            ask.robot_id,
            body.query or body.object_id or body.position,
            reply.status_code,
            f" {reply.record.goal_id} {reply.record.status}" if reply.record else f": {reply.message}",
        )
        query.reply(query.key_expr, reply.encode())
