"""REST bodies of the gateway (/v1). World frame, metres, seconds."""

import math
from typing import Annotated, Literal

from pydantic import BaseModel, Field, field_validator, model_validator

from liftnav.goal_record import GoalState, TrajectoryOut
from liftnav.messages import ObjectChange, ObjectInstance

Position = Annotated[list[float], Field(min_length=3, max_length=3, description="[x, y, z] world frame, metres")]


class GoalCreate(BaseModel):
    """Exactly one of `query`, `object_id` or `position`."""

    query: Annotated[str, Field(min_length=1, max_length=200, examples=["go to the tv"])] | None = None
    object_id: Annotated[int, Field(ge=0)] | None = None
    position: Position | None = None
    goal_mode: Literal["approach", "centroid"] = Field(
        "approach", description="approach: stop at a free point in front of the object; centroid: the paper's mode"
    )

    @field_validator("position")
    @classmethod
    def _finite(cls, value):
        if value is not None and not all(math.isfinite(v) for v in value):
            raise ValueError("position must hold three finite numbers")
        return value

    @model_validator(mode="after")
    def _exactly_one(self) -> "GoalCreate":
        given = [name for name in ("query", "object_id", "position") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of query, object_id or position (got {given or 'none'})")
        return self


class ObjectOut(BaseModel):
    id: int
    label: str
    centroid: list[float]
    aabb_min: list[float]
    aabb_max: list[float]
    score: float
    observations: int
    state: Literal["present", "missing"] = Field(description="missing: its place was seen empty (see its history)")
    missing_since_ns: int | None = None

    @classmethod
    def from_instance(cls, instance: ObjectInstance) -> "ObjectOut":
        return cls(
            id=instance.id,
            label=instance.label,
            centroid=list(instance.centroid_world_m),
            aabb_min=list(instance.aabb_min_world_m),
            aabb_max=list(instance.aabb_max_world_m),
            score=instance.score,
            observations=instance.observations,
            state=instance.state,
            missing_since_ns=instance.missing_since_ns,
        )


class ObjectChangeOut(BaseModel):
    """One change of an object in the registry (`liftnav.ObjectChange`)."""

    object_id: int
    label: str
    kind: Literal["appeared", "moved", "missing", "found", "removed"]
    stamp_ns: int = Field(description="the frame that decided it")
    position: list[float] = Field(description="where it is (missing, removed: where it was), world frame, metres")
    from_position: list[float] | None = Field(None, description="moved: where it was")
    evidence: str

    @classmethod
    def from_change(cls, change: ObjectChange) -> "ObjectChangeOut":
        return cls(
            object_id=change.object_id,
            label=change.label,
            kind=change.kind,
            stamp_ns=change.stamp_ns,
            position=list(change.position_world_m),
            from_position=None if change.from_world_m is None else list(change.from_world_m),
            evidence=change.evidence,
        )


class RobotOut(BaseModel):
    robot_id: str
    position: list[float] = Field(description="last pose's position, world frame, metres")
    pose_stamp_ns: int
    pose_age_s: float
    map_version: int | None = None
    map_age_s: float | None = Field(None, description="seconds since the last map update the gateway saw")
    map_frames_through_stamp_ns: int | None = Field(
        None,
        description="the stamp of the newest frame the map holds (fused, its body volume cleared): the map "
        "has caught up with the robot's pose when it is at or after pose_stamp_ns",
    )
    object_count: int | None = None
    description_disagreement: str | None = Field(
        None, description="a sentence naming the services that describe this robot's body differently (ROBOT_*)"
    )
    services_alive: list[str] = Field(default_factory=list, description="services serving this robot (or all)")


class ServiceOut(BaseModel):
    name: str
    instance: str = Field(description="host-pid")
    robot_id: str = Field(description="the robot it serves, '*' for all")
    host: str
    pid: int
    device: str = Field(description="CPU or GPU")
    version: str | None
    alive: bool
    uptime_s: float | None
    received_per_s: float = Field(description="messages received per second over the last 10 s")
    received: int
    dropped: int
    state: str | None = Field(
        None,
        description="under a supervisor: running, starting, backing_off (exited, restart pending), or failed "
        "(could not start with its settings: its log's last line says why; not restarted)",
    )
    restarts: int | None = Field(None, description="times its supervisor started it again; none: unsupervised")
    last_exit_code: int | None = Field(None, description="how its last run ended (negative: killed by that signal)")
    restart_in_s: float | None = Field(None, description="backing_off: seconds until the restart")


class MapOut(BaseModel):
    robot_id: str
    map_version: int
    origin: list[float] = Field(description="corner of cell (0, 0, 0), world frame, metres")
    cell_size_m: float
    shape: list[int] = Field(description="cells along x, y, z")


class SnapshotOut(BaseModel):
    robot_id: str
    path: str = Field(description="the snapshot's directory on the mapper's machine")


class TrajectoryRecord(BaseModel):
    goal_id: str
    status: GoalState
    planner: str | None
    created_ns: int
    trajectory: TrajectoryOut
