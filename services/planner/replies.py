"""A plan query answered: the PlanReply for a request, given the robot's current grid and
registry (the service wires the bus to it; tests call it in-process)."""

import time

import numpy as np

from liftnav.messages import ArrayBlob, ObjectInstance, PlanReply, PlanRequest
from services.planner.frontiers import explored_m3
from services.planner.grid import InflatedGrid
from services.planner.planning import PlanFailure, PlannerParams, plan_exploration, plan_path, resolve_goal


def answer(
    request: PlanRequest,
    mapped: tuple[int, InflatedGrid] | None,
    objects: dict[int, ObjectInstance],
    params: PlannerParams,
    *,
    started_s: float,
    deadline_s: float,
) -> PlanReply:
    """The reply to `request` on the robot's (map version, grid), None before its first map;
    `objects` its registry by id; failures are replies with a reason code and a sentence.
    started_s: when handling began (time.monotonic), for planning_time_ms."""
    common = dict(request_id=request.request_id, planner=params.profile)
    if mapped is None:
        return PlanReply(
            ok=False,
            reason="no_map",
            message=f"no map has been received for robot "
            f"{request.robot_id!r} yet; is its mapper running and fed frames?",
            **common,
        )
    map_version, grid = mapped
    common["robot_radius_m"] = params.grid.robot_radius_m
    exploration = {}
    try:
        if request.goal_mode == "explore":
            band = request.explore_band_world_m  # every explore request has one
            path, frontiers = plan_exploration(
                grid,
                request.start_world_m,
                params=params,
                z_band_world_m=band,
                visited_world_m=np.asarray(request.visited_world_m, float).reshape(-1, 3),
                deadline_s=deadline_s,
                start_velocity_world_mps=request.start_velocity_world_mps,
            )
            exploration = {
                "frontiers_world_m": ArrayBlob.from_array(np.array([f.centroid_world_m for f in frontiers])),
                "explored_m3": explored_m3(grid.states, grid.cell_size_m),
            }
        else:
            goal_world_m, goal_box = resolve_goal(request, objects)
            path = plan_path(
                grid,
                request.start_world_m,
                goal_world_m,
                params=params,
                goal_box_world_m=goal_box,
                deadline_s=deadline_s,
                start_velocity_world_mps=request.start_velocity_world_mps,
            )
    except PlanFailure as failure:
        if failure.reason == "no_frontier":
            exploration = {"explored_m3": explored_m3(grid.states, grid.cell_size_m)}
        return PlanReply(
            ok=False,
            reason=failure.reason,
            message=failure.message,
            map_version=map_version,
            planning_time_ms=(time.monotonic() - started_s) * 1000,
            **common,
            **exploration,
        )
    if not path.verified:  # never handed over: the navigator flies only what keeps the robot radius
        return PlanReply(
            ok=False,
            reason="unsafe_trajectory",
            message=f"the only path found ({path.planner}, seed by {path.search}) comes {path.min_clearance_m:.3f} m "
            f"from a mapped surface, closer than the robot radius {params.grid.robot_radius_m} m"
            + ("" if path.fallback_reason is None else f" ({path.fallback_reason})"),
            min_clearance_m=path.min_clearance_m,
            fallback_reason=path.fallback_reason,
            map_version=map_version,
            planning_time_ms=(time.monotonic() - started_s) * 1000,
            **{**common, "planner": path.planner},
            **exploration,
        )
    return PlanReply(
        ok=True,
        message=(
            f"degree-8 B-spline optimised over the whole path from the A* seed ({path.planner} profile), "
            f"{path.le_length_m:.2f} m in {path.times_s[-1]:.1f} s"
            if path.spline_world_m is not None
            else "A* seed path on the inflated grid, not optimised"
            + ("" if path.fallback_reason is None else f": {path.fallback_reason}")
        )
        + f"; seed by {path.search}"
        + f"; it keeps {path.min_clearance_m:.3f} m from the map",
        min_clearance_m=path.min_clearance_m,
        verified=path.verified,
        map_version=map_version,
        planning_time_ms=(time.monotonic() - started_s) * 1000,
        goal_world_m=tuple(path.goal_world_m),
        points_world_m=ArrayBlob.from_array(path.points_world_m),
        times_s=ArrayBlob.from_array(path.times_s),
        request_id=request.request_id,
        planner=path.planner,
        fallback_reason=path.fallback_reason,
        robot_radius_m=params.grid.robot_radius_m,
        **exploration,
    )
