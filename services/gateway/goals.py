"""/v1/robots/{robot_id}/goals: semantic goals ("go to the tv"), object ids or positions. The
gateway resolves what a goal names (a phrase to a class and an instance of it, from the lifter's
registry); the navigator (services/navigator) owns the goal from there, and its record is the
reply: accepted -> planning -> handed_over (the planner's verified trajectory published to the
robot) -> executing -> arrived, or exploring for a class not seen yet, or failed (reason code +
sentence, and Nav2's code for it) or canceled (liftnav/goal_record.py has the state machine)."""

import logging
from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request

from liftnav.bus_queries import QueryRefused, ServiceTimeout, ServiceUnavailable
from liftnav.goal_record import REFUSALS, GoalRecord, GoalReply, GoalState, NavigateRequest, Resolution, Target
from liftnav.messages import ObjectInstance, PlanRequest
from liftnav.polyline import path_length_m
from services.gateway.bus_client import GatewayBus
from services.gateway.class_matcher import MIN_SIMILARITY, ClassMatcher, PhraseModelUnavailable
from services.gateway.deps import BusDep, require_robot
from services.gateway.instance_choice import NoSuchInstance, RouteLength, Undecided, box_distance_m, choose_instance
from services.gateway.phrases import parse_phrase, resolve_label
from services.gateway.schemas import GoalCreate, TrajectoryRecord

router = APIRouter(prefix="/v1/robots", tags=["goals"])
log = logging.getLogger(__name__)


def known_labels(objects: list[ObjectInstance]) -> str:
    return ", ".join(sorted({o.label for o in objects})) or "none yet"


def _class_of(matcher: ClassMatcher, text: str, objects: list[ObjectInstance], query: str, robot_id: str):
    """(label, by, similarity) of a phrase's object words: the synonym table first, then the most
    similar class the robot has seen; HTTPException 404 when neither names one."""
    label = resolve_label(text)
    if label is not None:
        return label, "synonym", None
    seen = sorted({o.label for o in objects})
    try:
        match = matcher.match(text, seen) if text else None
    except PhraseModelUnavailable as exc:
        raise HTTPException(
            404,
            f"{query!r} names no object class LiftNav knows by synonym, and {exc}; objects seen "
            f"by {robot_id}: {known_labels(objects)}.",
        ) from exc
    if match is None:
        raise HTTPException(
            404,
            f"{query!r} names no object class LiftNav knows, nor one like an object {robot_id} has seen (similarity "
            f"below {MIN_SIMILARITY}); objects seen by {robot_id}: {known_labels(objects)}.",
        )
    return match.label, "similarity", match.similarity


def _route_lengths(bus: GatewayBus, robot_id: str, start: np.ndarray, candidates: list[ObjectInstance]) -> dict:
    """{id: RouteLength} from the robot to each candidate's approach point: the planned path, or
    the straight line to its box when the planner cannot plan it (logged)."""
    lengths = {}
    for o in candidates:
        straight = box_distance_m(o, start)
        try:
            reply = bus.plan(
                PlanRequest(
                    robot_id=robot_id,
                    request_id=f"route-{o.id}",
                    start_world_m=tuple(start),
                    goal_object=o,
                    goal_mode="approach",
                    timeout_s=bus.plan_timeout_s,
                )
            )
        except (ServiceUnavailable, QueryRefused) as exc:
            log.warning("no route length to %s #%d (%s): the straight line instead", o.label, o.id, exc)
            lengths[o.id] = RouteLength(straight, planned=False, reachable=True)
            continue
        if reply.ok:
            lengths[o.id] = RouteLength(path_length_m(reply.points_world_m.to_array()), planned=True, reachable=True)
        else:
            log.info("no route to %s #%d (%s): the straight line instead", o.label, o.id, reply.reason)
            lengths[o.id] = RouteLength(straight, planned=False, reachable=reply.reason != "goal_unreachable")
    return lengths


def _missing(o: ObjectInstance, robot_id: str) -> str:
    return (
        f"the {o.label} (object {o.id}) is missing: {robot_id} saw its place empty "
        f"(GET /v1/robots/{robot_id}/objects/{o.id}/history says what was seen)"
    )


def _removal(bus: GatewayBus, robot_id: str, object_id: int) -> str:
    """What the object's history says of its end, as a clause (empty where it has none)."""
    try:
        changes = bus.object_history(robot_id, object_id)
    except (QueryRefused, ServiceUnavailable, ServiceTimeout):
        return ""
    last = changes[-1] if changes else None
    return f" any more: it was removed ({last.evidence})" if last is not None and last.kind == "removed" else ""


def _target(o: ObjectInstance) -> Target:
    return Target(object_id=o.id, label=o.label, position=list(o.centroid_world_m))


def _target_object(
    bus: GatewayBus, matcher: ClassMatcher, robot_id: str, body: GoalCreate, start: np.ndarray
) -> tuple[ObjectInstance | None, str | None, Resolution | None]:
    """(the object a goal names, or None for a position goal; the class to explore for when the
    registry holds none of it; how the query was resolved); HTTPException when there is none
    (404) or its qualifier cannot decide between instances (409, with the candidates)."""
    if body.position is not None:
        return None, None, None
    objects = bus.objects(robot_id)
    if body.object_id is not None:
        for instance in objects:
            if instance.id == body.object_id:
                if instance.state == "missing":
                    raise HTTPException(409, f"{_missing(instance, robot_id)}; the goal was not planned.")
                return instance, None, Resolution(label=instance.label, by="object_id", choice="by object_id")
        raise HTTPException(
            404,
            f"robot {robot_id!r} has no object {body.object_id}{_removal(bus, robot_id, body.object_id)}; "
            f"known labels: {known_labels(objects)}.",
        )
    phrase = parse_phrase(body.query)
    label, by, similarity = _class_of(matcher, phrase.object_text, objects, body.query, robot_id)
    missing = [o for o in objects if o.label == label and o.state == "missing"]
    objects = [o for o in objects if o.state == "present"]  # a missing object is no goal
    candidates = [o for o in objects if o.label == label]
    if not candidates and missing:
        raise HTTPException(
            409, f"{body.query!r}: {'; '.join(_missing(o, robot_id) for o in missing)}; no other {label} is known."
        )
    if not candidates:
        if phrase.instance_id is not None or phrase.near_text is not None:
            raise HTTPException(
                404, f"{body.query!r}: {robot_id} has seen no {label} yet; objects seen: {known_labels(objects)}."
            )
        return None, label, Resolution(label=label, by=by, similarity=similarity, choice="none seen yet: explored for")
    references = []
    if phrase.near_text is not None:
        near_label, _, _ = _class_of(matcher, phrase.near_text, objects, body.query, robot_id)
        references = [o for o in objects if o.label == near_label]
    try:
        choice = choose_instance(
            candidates, phrase, references=references, route_lengths=lambda c: _route_lengths(bus, robot_id, start, c)
        )
    except NoSuchInstance as exc:
        raise HTTPException(404, f"{body.query!r}: {exc}.") from exc
    except Undecided as exc:
        raise HTTPException(
            409, {"message": f"{body.query!r}: {exc}.", "candidates": [_target(o).model_dump() for o in exc.candidates]}
        ) from exc
    resolution = Resolution(
        label=label, by=by, similarity=similarity, choice=choice.how, alternatives=[_target(o) for o in choice.others]
    )
    return choice.instance, None, resolution


# a first leg's outcome that is the request's or the bus's fault, not the goal's: the HTTP status it answers
FIRST_PLAN_STATUS = {"busy": 429, "planner_unavailable": 503, "timeout": 504, "planner_refused": 502}


def _reply_record(reply: GoalReply) -> GoalRecord:
    """The record a navigator's reply holds; its refusal as the HTTP error it stands for."""
    if reply.refusal == "storage_error":  # the navigator's disk: read-only, full
        raise HTTPException(507, f"{reply.message}; the goal was not planned. Free disk space or make the file "
                                 "writable, then send it again.")  # fmt: skip
    if reply.refusal is not None:
        raise HTTPException(REFUSALS[reply.refusal], f"{reply.message}.")
    return reply.record


def _first_plan_error(goal: GoalRecord, position_given: bool) -> Exception | None:
    """The HTTP error a goal whose first leg failed for the bus's or the request's sake answers
    (its record is kept, failed); None for an outcome that is the goal's own (201)."""
    if goal.status != GoalState.FAILED:
        return None
    if goal.reason == "goal_outside_map" and position_given:
        return HTTPException(422, f"{goal.message}.")
    code = FIRST_PLAN_STATUS.get(goal.reason)
    if code is None:
        return None
    if code == 502:
        return HTTPException(502, f"the planner refused the plan request: {goal.message}. Check that the navigator "
                                  "and the planner run the same LiftNav version.")  # fmt: skip
    if code == 503:  # the app's handler says it as for any service that is not on the bus
        return ServiceUnavailable(goal.message)
    if code == 504:
        return ServiceTimeout(goal.message)
    return HTTPException(429, f"{goal.message}.", headers={"Retry-After": "1"})


@router.post("/{robot_id}/goals", status_code=201, response_model=GoalRecord)
def create_goal(robot_id: str, body: GoalCreate, bus: BusDep, request: Request) -> GoalRecord:
    """A new goal, after its first leg: the navigator plans from the robot's current pose (a
    goal the robot was under way on is canceled first) and hands the trajectory to the robot
    (`handed_over`). A query for a class not seen yet is `exploring`: the robot looks for it
    frontier by frontier. The record says what the planner answered."""
    return start_goal(robot_id, body, bus, request.app.state.class_matcher)


def start_goal(robot_id: str, body: GoalCreate, bus: GatewayBus, matcher: ClassMatcher) -> GoalRecord:
    """create_goal's work, for REST and for the bus's goal asks (goal_asks.py): the goal record, or
    the HTTPException (or ServiceUnavailable) REST answers."""
    require_robot(bus, robot_id)
    start = bus.position_of(robot_id)
    target_object, explore_for, resolution = _target_object(bus, matcher, robot_id, body, start)
    position = body.position if target_object is None else list(target_object.centroid_world_m)
    target = Target(
        object_id=None if target_object is None else target_object.id,
        label=explore_for if target_object is None else target_object.label,
        position=position,
    )
    navigate = NavigateRequest(
        robot_id=robot_id,
        query=body.query,
        goal_object=target_object,
        position=None if target_object is not None or explore_for is not None else tuple(body.position),
        explore_for=explore_for,
        goal_mode=body.goal_mode,
        target=target,
        resolution=resolution,
    )
    try:
        goal = _reply_record(bus.navigate(navigate))
    except QueryRefused as exc:  # the navigator refused the request the gateway built: versions disagree
        raise HTTPException(502, f"the navigator refused the goal: {exc}. Check that the gateway and the "
                                 "navigator run the same LiftNav version.") from exc  # fmt: skip
    error = _first_plan_error(goal, body.position is not None)
    if error is not None:
        raise error
    return goal


@router.get("/{robot_id}/goals", response_model=list[GoalRecord])
def read_goals(robot_id: str, bus: BusDep) -> list[GoalRecord]:
    """The robot's goals, oldest first, as the navigator records them."""
    return bus.goals(robot_id)


@router.get("/{robot_id}/goals/{goal_id}", response_model=GoalRecord)
def read_goal(robot_id: str, goal_id: str, bus: BusDep) -> GoalRecord:
    goals = bus.goals(robot_id, goal_id=goal_id)
    if not goals:
        raise HTTPException(404, f"robot {robot_id!r} has no goal {goal_id!r}.")
    return goals[0]


@router.post("/{robot_id}/goals/{goal_id}/cancel", response_model=GoalRecord)
def cancel_goal(robot_id: str, goal_id: str, bus: BusDep) -> GoalRecord:
    """Cancels a goal that has not ended (a robot under way on it is told to brake where it is);
    an arrived, failed or canceled goal answers 409."""
    return _reply_record(bus.cancel_goal(robot_id, goal_id))


@router.get("/{robot_id}/trajectories", response_model=list[TrajectoryRecord])
def read_trajectories(
    robot_id: str, bus: BusDep, limit: Annotated[int, Query(ge=1, le=1000)] = 20
) -> list[TrajectoryRecord]:
    """The robot's planned trajectories, newest first (its current one first)."""
    records = [
        TrajectoryRecord(
            goal_id=g.goal_id, status=g.status, planner=g.planner, created_ns=g.created_ns, trajectory=g.trajectory
        )
        for g in reversed(bus.goals(robot_id))
        if g.trajectory is not None
    ]
    return records[:limit]
