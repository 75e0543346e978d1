"""/v1/robots/{robot_id}/goals: semantic goals ("go to the tv"), object ids or positions,
planned through the planner's bus queryable. A goal moves accepted -> planning -> succeeded |
failed (reason code + sentence, and Nav2's code for it); the reply carries the trajectory. Only a
trajectory the planner verified (it keeps the robot radius from the map all along) succeeds and
is published to the robot; any other is `unsafe_trajectory`. A robot that flies its trajectories
(the simulator) publishes its progress, and the goal goes on: succeeded -> executing (distance
and time left, replans) -> arrived; a query for a class not seen yet explores for it (exploring
-> executing -> arrived, or failed not_found). The navigator (navigator.py) keeps each goal going
after its first plan. A cancel tells the robot to brake where it is, and a new goal replaces the
one it flies (canceled, the new one planned from where the robot comes to rest)."""

import logging
from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request

from liftnav.messages import ObjectInstance, PlanRequest
from liftnav.polyline import path_length_m
from services.gateway.bus_client import GatewayBus, QueryRefused, ServiceUnavailable
from services.gateway.class_matcher import MIN_SIMILARITY, ClassMatcher, PhraseModelUnavailable
from services.gateway.deps import BusDep, GoalsDep, require_robot
from services.gateway.instance_choice import NoSuchInstance, RouteLength, Undecided, box_distance_m, choose_instance
from services.gateway.navigator import ACTIVE, TERMINAL, Navigator, known_labels
from services.gateway.phrases import parse_phrase, resolve_label
from services.gateway.schemas import GoalCreate, GoalOut, Resolution, Target, TrajectoryRecord

router = APIRouter(prefix="/v1/robots", tags=["goals"])
log = logging.getLogger(__name__)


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
                return instance, None, Resolution(label=instance.label, by="object_id", choice="by object_id")
        raise HTTPException(
            404, f"robot {robot_id!r} has no object {body.object_id}; known labels: {known_labels(objects)}."
        )
    phrase = parse_phrase(body.query)
    label, by, similarity = _class_of(matcher, phrase.object_text, objects, body.query, robot_id)
    candidates = [o for o in objects if o.label == label]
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


def _check_in_map(bus: GatewayBus, robot_id: str, position: list[float]) -> None:
    robot_map = bus.maps.get(robot_id)
    if robot_map is None:
        return  # the planner answers no_map, recorded with the goal
    low, high = robot_map.extent_world_m()
    if np.any(np.asarray(position) < low) or np.any(np.asarray(position) >= high):
        spans = ", ".join(f"{axis} {a:.2f} to {b:.2f}" for axis, a, b in zip("xyz", low, high))
        raise HTTPException(422, f"position {position} is outside the map of {robot_id}, which spans {spans} m.")


@router.post("/{robot_id}/goals", status_code=201, response_model=GoalOut)
def create_goal(robot_id: str, body: GoalCreate, bus: BusDep, goals: GoalsDep, request: Request) -> GoalOut:
    """Plan from the robot's current pose to the goal; the reply holds the outcome. A query for a
    class not seen yet is `exploring`: the robot looks for it frontier by frontier."""
    require_robot(bus, robot_id)
    navigator: Navigator = request.app.state.navigator
    if body.position is not None:
        _check_in_map(bus, robot_id, body.position)
    start = bus.position_of(robot_id)
    matcher = request.app.state.class_matcher
    target_object, explore_for, resolution = _target_object(bus, matcher, robot_id, body, start)
    position = body.position if target_object is None else list(target_object.centroid_world_m)
    goal = goals.create(robot_id, body.query)
    with navigator.robot_lock(robot_id):
        if _replace_active_goals(bus, navigator, robot_id, goal.goal_id):
            start = bus.position_of(robot_id)  # where it came to rest: a trajectory starts at rest
        target = Target(
            object_id=None if target_object is None else target_object.id,
            label=explore_for if target_object is None else target_object.label,
            position=position,
        )
        goal = goal.model_copy(update={"status": "planning", "target": target, "resolution": resolution})
        goals.save(goal)
        common = dict(
            robot_id=robot_id, request_id=goal.goal_id, start_world_m=tuple(start), timeout_s=bus.plan_timeout_s
        )
        if explore_for is not None:
            band = navigator.explore_band_world_m(robot_id)
            plan_request = PlanRequest(goal_mode="explore", explore_band_world_m=band, **common)
        else:
            plan_request = PlanRequest(
                goal_world_m=tuple(position), goal_object=target_object, goal_mode=body.goal_mode, **common
            )
        try:
            goal = navigator.first_plan(goal, plan_request, target=target_object, label=explore_for)
        except QueryRefused as exc:  # the planner refused the request the gateway built: versions disagree
            raise HTTPException(502, f"the planner refused the plan request: {exc}. Check that the gateway and the "
                                     "planner run the same LiftNav version.") from exc  # fmt: skip
    if goal.reason == "busy":  # back-pressure: the goal is refused, not failed
        raise HTTPException(429, f"{goal.message}.", headers={"Retry-After": "1"})
    return goal


@router.get("/{robot_id}/goals", response_model=list[GoalOut])
def read_goals(robot_id: str, goals: GoalsDep) -> list[GoalOut]:
    return goals.for_robot(robot_id)


@router.get("/{robot_id}/goals/{goal_id}", response_model=GoalOut)
def read_goal(robot_id: str, goal_id: str, goals: GoalsDep) -> GoalOut:
    goal = goals.get(goal_id)
    if goal is None or goal.robot_id != robot_id:
        raise HTTPException(404, f"robot {robot_id!r} has no goal {goal_id!r}.")
    return goal


BRAKE_WAIT_S = 3.0  # a replaced goal's robot brakes from v_max within v_max / a_max (1 s), poses lag


def _replace_active_goals(bus: GatewayBus, navigator: Navigator, robot_id: str, new_goal_id: str) -> bool:
    """A new goal replaces the one the robot flies: that one is canceled (the robot brakes) and the
    new one is planned from where it comes to rest. True when there was one."""
    replaced = navigator.replace_active(robot_id, new_goal_id)
    if replaced and not bus.wait_at_rest(robot_id, timeout_s=BRAKE_WAIT_S):
        log.warning("robot %s did not come to rest within %.0f s of its goal's cancel; planning goal %s from its "
                    "last pose", robot_id, BRAKE_WAIT_S, new_goal_id)  # fmt: skip
    return bool(replaced)


@router.post("/{robot_id}/goals/{goal_id}/cancel", response_model=GoalOut)
def cancel_goal(robot_id: str, goal_id: str, goals: GoalsDep, bus: BusDep, request: Request) -> GoalOut:
    """Cancels a goal that is accepted, planning, succeeded, executing or exploring (the robot is
    told to brake where it is); an arrived, failed or canceled goal answers 409."""
    goal = read_goal(robot_id, goal_id, goals)
    if goal.status in TERMINAL:
        raise HTTPException(409, f"goal {goal_id!r} is already {goal.status}; there is nothing to cancel.")
    request.app.state.navigator.cancel(goal_id)
    if goal.status in ACTIVE:
        bus.publish_cancel(robot_id, goal_id)
    goal = goal.model_copy(update={"status": "canceled", "message": f"canceled after {goal.status}"})
    goals.save(goal)
    return goal


@router.get("/{robot_id}/trajectories", response_model=list[TrajectoryRecord])
def read_trajectories(
    robot_id: str, goals: GoalsDep, limit: Annotated[int, Query(ge=1, le=1000)] = 20
) -> list[TrajectoryRecord]:
    """The robot's planned trajectories, newest first (its current one first)."""
    records = [
        TrajectoryRecord(
            goal_id=g.goal_id, status=g.status, planner=g.planner, created_ns=g.created_ns, trajectory=g.trajectory
        )
        for g in reversed(goals.for_robot(robot_id))
        if g.trajectory is not None
    ]
    return records[:limit]
