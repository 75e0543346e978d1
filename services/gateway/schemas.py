"""REST bodies of the gateway (/v1). World frame, metres, seconds."""

import math
from typing import Annotated, Literal

from pydantic import BaseModel, Field, field_validator, model_validator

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


class Target(BaseModel):
    object_id: int | None
    label: str | None
    position: list[float]


class TrajectoryOut(BaseModel):
    points: list[list[float]]
    times_s: list[float]


GoalStatus = Literal["accepted", "planning", "succeeded", "failed", "canceled"]


class GoalOut(BaseModel):
    goal_id: str
    robot_id: str
    status: GoalStatus
    query: str | None = None
    target: Target | None = None
    goal_position: list[float] | None = Field(None, description="where the trajectory ends (the approach point)")
    trajectory: TrajectoryOut | None = None
    planning_time_ms: float | None = None
    planner: str | None = None
    reason: str | None = None
    message: str = ""
    created_ns: int


class RobotOut(BaseModel):
    robot_id: str
    position: list[float]
    pose_stamp_ns: int
