"""A goal's record and its state machine: what the navigator keeps of a goal from acceptance to its
end, publishes on every change (keys.goal_state) and answers for (keys.navigate, keys.goals); the
gateway serves it as the REST body of a goal. World frame, metres, seconds.

States (GoalState), and the only changes between them (TRANSITIONS):

- accepted -> planning: the navigator took the goal and asks the planner for its first leg.
- planning -> handed_over: the planner's trajectory (verified: it keeps the robot radius from the
  map) was published to the robot. Nothing has moved yet: it is not a success.
- planning -> exploring: the class asked for is not in the registry; a leg to a frontier was handed
  over. exploring -> exploring: the robot flies it, looks around, the next frontier's leg.
- exploring -> handed_over: the lifter now holds the class; the leg to the object was handed over.
- handed_over -> executing: the robot reports it flies the trajectory (goal/progress).
  handed_over -> handed_over, executing -> executing: a replan handed over a new one.
- executing -> arrived: the robot reports it came to rest at the trajectory's end.
- any state before an end -> failed (reason code + sentence); the robot's states (handed_over,
  exploring, executing) -> canceled. A cancel waits for a first leg being planned; a goal the
  navigator's restart caught before its end fails (navigator_restarted), accepted or planning too.
"""

import enum
from typing import Annotated, ClassVar, Literal, Self

from pydantic import Field, model_validator

from liftnav.messages import Id, Message, Model, ObjectInstance, Vec3


class GoalState(enum.StrEnum):
    ACCEPTED = "accepted"
    PLANNING = "planning"
    HANDED_OVER = "handed_over"
    EXPLORING = "exploring"
    EXECUTING = "executing"
    ARRIVED = "arrived"
    FAILED = "failed"
    CANCELED = "canceled"


ENDED = frozenset({GoalState.ARRIVED, GoalState.FAILED, GoalState.CANCELED})
# the robot has (or flies) a trajectory of the goal: a cancel must brake it
UNDER_WAY = frozenset({GoalState.HANDED_OVER, GoalState.EXPLORING, GoalState.EXECUTING})
_ENDS = {GoalState.FAILED, GoalState.CANCELED}
TRANSITIONS: dict[GoalState, frozenset[GoalState]] = {
    GoalState.ACCEPTED: frozenset({GoalState.PLANNING, GoalState.FAILED}),
    GoalState.PLANNING: frozenset({GoalState.HANDED_OVER, GoalState.EXPLORING, GoalState.FAILED}),
    GoalState.HANDED_OVER: frozenset({GoalState.HANDED_OVER, GoalState.EXECUTING, *_ENDS}),
    GoalState.EXPLORING: frozenset({GoalState.EXPLORING, GoalState.HANDED_OVER, *_ENDS}),
    GoalState.EXECUTING: frozenset({GoalState.EXECUTING, GoalState.ARRIVED, *_ENDS}),
    GoalState.ARRIVED: frozenset(),
    GoalState.FAILED: frozenset(),
    GoalState.CANCELED: frozenset(),
}


class IllegalTransition(ValueError):
    """A change of state the state machine does not have (a bug in whoever asked for it)."""


def check_transition(before: GoalState, after: GoalState) -> None:
    """Raises IllegalTransition unless `before -> after` is one of TRANSITIONS, or no change of a
    state that has not ended (a record updated in place: its progress)."""
    if after == before and before not in ENDED:
        return
    if after not in TRANSITIONS[before]:
        allowed = ", ".join(sorted(TRANSITIONS[before])) or "none: it has ended"
        raise IllegalTransition(f"a goal that is {before} cannot become {after} (allowed: {allowed})")


class Target(Model):
    object_id: int | None
    label: str | None
    position: list[float] | None = Field(description="the object's centroid or the goal's point; none while exploring")


class Resolution(Model):
    """How a goal's query became its object."""

    label: str
    by: Literal["synonym", "similarity", "object_id"] = Field(description="how the class was found")
    similarity: float | None = Field(None, description="by similarity: the cosine similarity to the class")
    choice: str = Field(description="how the instance was chosen among those of its class")
    alternatives: list[Target] = Field(default_factory=list, description="the class's other instances")


class TrajectoryOut(Model):
    points: list[list[float]]
    times_s: list[float]


class GoalRecord(Message):
    """One goal, as the navigator keeps it. `status` moves only along TRANSITIONS."""

    SCHEMA: ClassVar[str] = "liftnav.GoalRecord/1"
    goal_id: str
    robot_id: str
    status: GoalState
    query: str | None = None
    target: Target | None = None
    resolution: Resolution | None = None
    goal_position: list[float] | None = Field(None, description="where the trajectory ends (the approach point)")
    trajectory: TrajectoryOut | None = None
    planning_time_ms: float | None = None
    planner: str | None = Field(None, description="the planner profile whose path this is (astar-seed on a fallback)")
    fallback_reason: str | None = Field(None, description="why the configured profile's path was not used")
    min_clearance_m: float | None = Field(
        None, description="least distance of the planned trajectory from the map's surfaces, every <= 2 cm"
    )
    verified: bool | None = Field(None, description="the trajectory keeps the robot radius from the map")
    reason: str | None = None
    nav2_error_code: int | None = Field(
        None, description="Nav2 ComputePathToPose error code of the outcome (0: none; 205 START_OCCUPIED, …)"
    )
    message: str = ""
    created_ns: int
    distance_remaining_m: float | None = Field(None, description="along the trajectory, while the robot flies it")
    eta_s: float | None = Field(None, description="the trajectory's time left, while the robot flies it")
    replans: int = Field(0, description="times the goal was replanned (the map or the target changed)")
    replan_reasons: list[str] = Field(default_factory=list, description="why, the last 10")
    flown_path: list[list[float]] | None = Field(None, description="where the robot has flown for it, every 0.1 m")
    frontiers: list[list[float]] | None = Field(None, description="exploring: the frontiers left (centroids)")
    frontiers_visited: int | None = Field(None, description="exploring: frontiers looked around at")
    explored_m3: float | None = Field(None, description="exploring: the volume the map knows")

    def changed(self, **update) -> Self:
        """This record with `update`; a new status must be a legal transition (IllegalTransition)."""
        if "status" in update:
            check_transition(self.status, GoalState(update["status"]))
        return self.model_validate(self.model_dump() | update)


class GoalRecords(Message):
    """A robot's goal records, oldest first."""

    SCHEMA: ClassVar[str] = "liftnav.GoalRecords/1"
    robot_id: Id
    goals: list[GoalRecord]


class NavigateRequest(Message):
    """A new goal for the navigator: exactly one of `goal_object` (the object the caller resolved),
    `position`, or `explore_for` (a class not seen yet: explored for, frontier by frontier). It
    replaces any goal the robot is under way on (that one is canceled, the robot brakes first)."""

    SCHEMA: ClassVar[str] = "liftnav.NavigateRequest/2"
    robot_id: Id
    query: str | None = None
    goal_object: ObjectInstance | None = None
    position: Vec3 | None = None
    explore_for: Annotated[str, Field(min_length=1, max_length=64)] | None = None
    goal_mode: Literal["approach", "centroid"] = "approach"
    target: Target | None = None
    resolution: Resolution | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> Self:
        given = [n for n in ("goal_object", "position", "explore_for") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of goal_object, position or explore_for (got {given or 'none'})")
        return self


class GoalCancelRequest(Message):
    """Cancel a goal: the robot brakes where it is when it was under way."""

    SCHEMA: ClassVar[str] = "liftnav.GoalCancelRequest/1"
    robot_id: Id
    goal_id: Annotated[str, Field(min_length=1, max_length=64)]


# why the navigator answered without a record; the gateway's HTTP status for each
REFUSALS = {"unknown_goal": 404, "already_ended": 409, "no_pose": 503, "storage_error": 507}


class GoalReply(Message):
    """The navigator's answer to a NavigateRequest or GoalCancelRequest: the goal's record, or a
    refusal (REFUSALS) with a sentence."""

    SCHEMA: ClassVar[str] = "liftnav.GoalReply/1"
    record: GoalRecord | None = None
    refusal: Literal[tuple(REFUSALS)] | None = None
    message: str = ""

    @model_validator(mode="after")
    def _record_or_refusal(self) -> Self:
        if (self.record is None) == (self.refusal is None):
            raise ValueError("a goal reply holds a record or a refusal, not both or neither")
        return self


class GoalAsk(Message):
    """A goal as REST's POST /v1/robots/{robot}/goals takes it (exactly one of query, object_id or
    position), for the gateway to resolve and hand to the navigator as a REST goal would be: what
    the ROS 2 bridge's NavigateToObject action asks. The gateway answers a GoalAskReply."""

    SCHEMA: ClassVar[str] = "liftnav.GoalAsk/1"
    robot_id: Id
    query: Annotated[str, Field(min_length=1, max_length=200)] | None = None
    object_id: Annotated[int, Field(ge=0)] | None = None
    position: Vec3 | None = None
    goal_mode: Literal["approach", "centroid"] = "approach"
    origin: Annotated[str, Field(max_length=200)] = Field("", description="who asks, for the gateway's log")


class GoalAskReply(Message):
    """The gateway's answer to a GoalAsk: the goal's record after its first leg (status_code 201),
    or the HTTP status REST would have answered and its sentence (no record)."""

    SCHEMA: ClassVar[str] = "liftnav.GoalAskReply/1"
    status_code: Annotated[int, Field(ge=200, le=599)]
    record: GoalRecord | None = None
    message: str = ""
