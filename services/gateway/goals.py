"""/v1/robots/{robot_id}/goals: semantic goals ("go to the tv"), object ids or positions,
planned through the planner's bus queryable. A goal moves accepted -> planning -> succeeded |
failed (reason code + sentence, and Nav2's code for it); the reply carries the trajectory. Only a
trajectory the planner verified (it keeps the robot radius from the map all along) succeeds and
is published to the robot; any other is `unsafe_trajectory`. A robot that flies its trajectories
(the simulator) publishes its progress, and the goal goes on: succeeded -> executing (distance
and time left) -> arrived; a cancel then tells the robot to brake where it is, and a new goal
replaces the one it flies (canceled, the new one planned from where the robot comes to rest)."""

import logging
from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request

from liftnav.messages import ArrayBlob, GoalProgress, ObjectInstance, PlanRequest, Trajectory, nav2_error_code
from services.gateway.bus_client import GatewayBus, QueryRefused, ServiceTimeout, ServiceUnavailable
from services.gateway.deps import BusDep, GoalsDep, require_robot
from services.gateway.goal_store import GoalStore
from services.gateway.phrases import resolve_label
from services.gateway.schemas import GoalCreate, GoalOut, Target, TrajectoryOut, TrajectoryRecord

router = APIRouter(prefix="/v1/robots", tags=["goals"])
log = logging.getLogger(__name__)


def _known_labels(objects: list[ObjectInstance]) -> str:
    return ", ".join(sorted({o.label for o in objects})) or "none yet"


def _target_object(bus: GatewayBus, robot_id: str, body: GoalCreate, start: np.ndarray) -> ObjectInstance | None:
    """The object a goal names, or None for a position goal; HTTPException when there is none."""
    if body.position is not None:
        return None
    objects = bus.objects(robot_id)
    if body.object_id is not None:
        for instance in objects:
            if instance.id == body.object_id:
                return instance
        raise HTTPException(
            404, f"robot {robot_id!r} has no object {body.object_id}; known labels: {_known_labels(objects)}."
        )
    label = resolve_label(body.query)
    if label is None:
        raise HTTPException(
            404,
            f"{body.query!r} names no object class LiftNav knows; "
            f"objects seen by {robot_id}: {_known_labels(objects)}.",
        )
    candidates = [o for o in objects if o.label == label]
    if not candidates:
        raise HTTPException(404, f"no {label} has been seen by {robot_id} yet; known labels: {_known_labels(objects)}.")
    # The best observed instance; among equals, the nearest.
    return max(
        candidates, key=lambda o: (o.observations, -float(np.linalg.norm(np.asarray(o.centroid_world_m) - start)))
    )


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
    """Plan from the robot's current pose to the goal; the reply holds the outcome."""
    require_robot(bus, robot_id)
    if body.position is not None:
        _check_in_map(bus, robot_id, body.position)
    start = bus.position_of(robot_id)
    target_object = _target_object(bus, robot_id, body, start)
    position = body.position if target_object is None else list(target_object.centroid_world_m)
    goal = goals.create(robot_id, body.query)
    if _replace_active_goals(bus, goals, robot_id, goal.goal_id):
        start = bus.position_of(robot_id)  # where it came to rest: a trajectory starts at rest
    target = Target(
        object_id=None if target_object is None else target_object.id,
        label=None if target_object is None else target_object.label,
        position=position,
    )
    goal = goal.model_copy(update={"status": "planning", "target": target})
    goals.save(goal)
    plan_request = PlanRequest(
        robot_id=robot_id,
        request_id=goal.goal_id,
        start_world_m=tuple(start),
        goal_world_m=tuple(position),
        goal_object=target_object,
        goal_mode=body.goal_mode,
        timeout_s=bus.plan_timeout_s,
    )
    try:
        reply = bus.plan(plan_request)
    except ServiceUnavailable as exc:  # down (503), or on the bus and too slow (ServiceTimeout: 504)
        reason = "timeout" if isinstance(exc, ServiceTimeout) else "planner_unavailable"
        failed = {"status": "failed", "reason": reason, "message": str(exc), "nav2_error_code": nav2_error_code(reason)}
        goals.save(goal.model_copy(update=failed))
        raise
    except QueryRefused as exc:  # the planner refused the request the gateway built: versions disagree
        failed = {"status": "failed", "reason": "planner_refused", "message": str(exc)}
        goals.save(goal.model_copy(update=failed | {"nav2_error_code": nav2_error_code("planner_refused")}))
        raise HTTPException(502, f"the planner refused the plan request: {exc}. Check that the gateway and the "
                                 "planner run the same LiftNav version.") from exc  # fmt: skip
    if reply.reason == "busy":  # back-pressure: the goal is refused, not failed
        goals.save(goal.model_copy(update={"status": "failed", "reason": "busy", "message": reply.message}))
        raise HTTPException(429, f"{reply.message}.", headers={"Retry-After": "1"})
    safe = reply.ok and reply.verified
    outcome = "succeeded" if safe else ("unsafe_trajectory" if reply.ok else str(reply.reason))
    request.app.state.metrics.plans.labels(reply.planner, outcome).observe(reply.planning_time_ms / 1000)
    update = {
        "planner": reply.planner,
        "fallback_reason": reply.fallback_reason,
        "planning_time_ms": reply.planning_time_ms,
        "message": reply.message,
        "min_clearance_m": reply.min_clearance_m,
        "verified": reply.verified if reply.ok else None,
        "nav2_error_code": nav2_error_code(None if safe else outcome),
    }
    if safe:
        points, times = reply.points_world_m.to_array(), reply.times_s.to_array()
        update |= {
            "status": "succeeded",
            "goal_position": list(reply.goal_world_m),
            "trajectory": TrajectoryOut(points=points.tolist(), times_s=times.tolist()),
        }
        bus.publish_trajectory(
            Trajectory(
                robot_id=robot_id,
                goal_id=goal.goal_id,
                planner=reply.planner,
                points_world_m=ArrayBlob.from_array(points),
                times_s=ArrayBlob.from_array(times),
            )
        )
    elif reply.ok:  # never handed to the robot: it does not keep the robot radius in the map
        update |= {
            "status": "failed",
            "reason": "unsafe_trajectory",
            "message": f"the planner's trajectory comes {reply.min_clearance_m:.3f} m from a mapped surface, "
            f"closer than the robot radius, so it was not handed to the robot ({reply.planner}: {reply.message})",
        }
    else:
        update |= {"status": "failed", "reason": reply.reason}
    goal = goal.model_copy(update=update)
    goals.save(goal)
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


TERMINAL = ("arrived", "failed", "canceled")
BRAKE_WAIT_S = 3.0  # a replaced goal's robot brakes from v_max within v_max / a_max (1 s), poses lag


def _replace_active_goals(bus: GatewayBus, goals: GoalStore, robot_id: str, new_goal_id: str) -> bool:
    """A new goal replaces the one the robot flies: that one is canceled (the robot brakes) and the
    new one is planned from where it comes to rest. True when there was one."""
    active = [g for g in goals.for_robot(robot_id) if g.status == "executing"]
    for old in active:
        bus.publish_cancel(robot_id, old.goal_id)
        goals.save(old.model_copy(update={"status": "canceled", "message": f"replaced by goal {new_goal_id}"}))
    if active and not bus.wait_at_rest(robot_id, timeout_s=BRAKE_WAIT_S):
        log.warning("robot %s did not come to rest within %.0f s of its goal's cancel; planning goal %s from its "
                    "last pose", robot_id, BRAKE_WAIT_S, new_goal_id)  # fmt: skip
    return bool(active)


@router.post("/{robot_id}/goals/{goal_id}/cancel", response_model=GoalOut)
def cancel_goal(robot_id: str, goal_id: str, goals: GoalsDep, bus: BusDep) -> GoalOut:
    """Cancels a goal that is accepted, planning, succeeded or executing (the robot is told to
    brake where it is); an arrived, failed or canceled goal answers 409."""
    goal = read_goal(robot_id, goal_id, goals)
    if goal.status in TERMINAL:
        raise HTTPException(409, f"goal {goal_id!r} is already {goal.status}; there is nothing to cancel.")
    if goal.status in ("succeeded", "executing"):
        bus.publish_cancel(robot_id, goal_id)
    goal = goal.model_copy(update={"status": "canceled", "message": f"canceled after {goal.status}"})
    goals.save(goal)
    return goal


def record_progress(goals: GoalStore, progress: GoalProgress) -> None:
    """A robot's progress on a goal's trajectory, into the goal's record (and its event)."""
    goal = goals.get(progress.goal_id)
    if goal is None or goal.robot_id != progress.robot_id or goal.status not in ("succeeded", "executing"):
        return  # not ours, or over: a canceled goal's robot says it stopped, which changes nothing
    update: dict = {"distance_remaining_m": round(progress.distance_remaining_m, 3), "eta_s": round(progress.eta_s, 2)}
    if progress.state == "executing":
        update["status"] = "executing"
    elif progress.state == "arrived":
        position = [round(v, 3) for v in progress.position_world_m]
        update |= {"status": "arrived", "message": f"arrived at {position}, at rest"}
    else:  # stopped without a cancel from here: the robot gave up
        update |= {"status": "failed", "reason": "stopped", "message": "the robot stopped short of the goal",
                   "nav2_error_code": nav2_error_code("stopped")}  # fmt: skip
    goals.save(goal.model_copy(update=update))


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
