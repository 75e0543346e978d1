"""Zenoh key expressions: one versioned prefix, one namespace per robot (docs/architecture.md, "The bus")."""

PREFIX = "liftnav/v1"
ANY_ROBOT = "*"


def rgbd(robot_id: str) -> str:
    return f"{PREFIX}/{robot_id}/rgbd"


def pose(robot_id: str) -> str:
    return f"{PREFIX}/{robot_id}/pose"


def pose_corrections(robot_id: str) -> str:
    """PoseCorrections: revised poses of past frames (a SLAM system's loop closure)."""
    return f"{PREFIX}/{robot_id}/pose/corrections"


def map_slices(robot_id: str) -> str:
    return f"{PREFIX}/{robot_id}/map/slices"


def people(robot_id: str) -> str:
    """PeopleSeen: the people the mapper kept out of the map lately, where they stand (obstacles
    for the planner while they are seen)."""
    return f"{PREFIX}/{robot_id}/map/people"


def map_moving(robot_id: str) -> str:
    """MapMoving: the mapper fuses its map again at corrected poses; the next version is moved."""
    return f"{PREFIX}/{robot_id}/map/moving"


def fused_depth(robot_id: str) -> str:
    return f"{PREFIX}/{robot_id}/map/depth"


def map_view(robot_id: str) -> str:
    """Queryable: SplatRenderRequest -> MapView, the TSDF's fused colour seen from a pose (the
    photo view where no splatter runs)."""
    return f"{PREFIX}/{robot_id}/map/view"


def map_snapshot(robot_id: str) -> str:
    """Queryable: save the robot's map now; replies with the snapshot's path."""
    return f"{PREFIX}/{robot_id}/map/snapshot"


def splat_render(robot_id: str) -> str:
    """Queryable: SplatRenderRequest -> SplatView, the Gaussian splat seen from a pose."""
    return f"{PREFIX}/{robot_id}/gs/render"


def splat_snapshot(robot_id: str) -> str:
    """Queryable: save the robot's splat now (.ply); replies with its path."""
    return f"{PREFIX}/{robot_id}/gs/snapshot"


def splat_ply(robot_id: str) -> str:
    """Queryable: the robot's splat as it is now, the bytes of a 3DGS .ply."""
    return f"{PREFIX}/{robot_id}/gs/ply"


def detections(robot_id: str) -> str:
    return f"{PREFIX}/{robot_id}/detections"


def objects(robot_id: str) -> str:
    return f"{PREFIX}/{robot_id}/objects"


def object_changes(robot_id: str) -> str:
    """Pub/sub: ObjectChange, each change of the registry (appeared, moved, missing, found, removed)."""
    return f"{PREFIX}/{robot_id}/objects/changes"


def object_history(robot_id: str) -> str:
    """Queryable: `?id=N` -> ObjectHistory, one object's changes (the lifter)."""
    return f"{PREFIX}/{robot_id}/objects/history"


def plan(robot_id: str) -> str:
    """Queryable: PlanRequest -> PlanReply (the planner)."""
    return f"{PREFIX}/{robot_id}/plan"


def plan_check(robot_id: str) -> str:
    """Queryable: TrajectoryCheck -> TrajectoryCheckReply, a trajectory against the map now (the planner)."""
    return f"{PREFIX}/{robot_id}/plan/check"


def navigate(robot_id: str) -> str:
    """Queryable: NavigateRequest -> GoalReply, a new goal after its first leg (the navigator)."""
    return f"{PREFIX}/{robot_id}/navigate"


def navigate_cancel(robot_id: str) -> str:
    """Queryable: GoalCancelRequest -> GoalReply (the navigator)."""
    return f"{PREFIX}/{robot_id}/navigate/cancel"


def goal_ask(robot_id: str) -> str:
    """Queryable: GoalAsk -> GoalAskReply, a goal resolved as REST's POST goals (the gateway)."""
    return f"{PREFIX}/{robot_id}/goals/ask"


def goals(robot_id: str) -> str:
    """Queryable: the robot's GoalRecords, oldest first (the navigator)."""
    return f"{PREFIX}/{robot_id}/goals"


def goal_state(robot_id: str) -> str:
    """Pub/sub: a goal's GoalRecord, on every change (the navigator)."""
    return f"{PREFIX}/{robot_id}/goal/state"


def goal_progress(robot_id: str) -> str:
    """Pub/sub: how far the robot has come on its goal's trajectory (what executes it publishes)."""
    return f"{PREFIX}/{robot_id}/goal/progress"


def goal_cancel(robot_id: str) -> str:
    """Pub/sub: stop the goal's trajectory where the robot is."""
    return f"{PREFIX}/{robot_id}/goal/cancel"


def trajectory(robot_id: str) -> str:
    return f"{PREFIX}/{robot_id}/trajectory"


def sim_edit(robot_id: str) -> str:
    """Queryable: a simulated robot's world changed now (liftnav_tools/sim/world_edits.py, JSON)."""
    return f"{PREFIX}/{robot_id}/sim/edit"


def alive(service: str, instance: str) -> str:
    """Liveliness token of one running service instance (`@` chunks match only literally)."""
    return f"{PREFIX}/@alive/{service}/{instance}"


ALIVE_ALL = f"{PREFIX}/@alive/**"


def status(service: str, instance: str) -> str:
    """Queryable of one service instance: JSON with its message counters and settings summary."""
    return f"{PREFIX}/@status/{service}/{instance}"


STATUS_ALL = f"{PREFIX}/@status/**"


def robot_of(key: str) -> str:
    """The robot namespace of a concrete key, e.g. 'liftnav/v1/robot1/rgbd' -> 'robot1'."""
    parts = str(key).split("/")
    if len(parts) < 4 or "/".join(parts[:2]) != PREFIX:
        raise ValueError(f"key {key!r} is not under {PREFIX}/<robot>/...")
    return parts[2]
