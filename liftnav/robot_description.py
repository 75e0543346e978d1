"""The robot's body as every service needs it, defined once: its radius (the planner keeps it from
the map, and checks the trajectory ahead against it for the navigator), the volume the mapper clears
around it at every pose, where that body sits relative to the camera, and the limits its
trajectories are timed under.

One description per robot, from ROBOT_* environment variables for every robot a process serves,
and ROBOT_FLEET (JSON: robot id -> fields) for a robot whose body differs from the rest:

    ROBOT_RADIUS_M=0.2 ROBOT_V_MAX_MPS=0.5
    ROBOT_FLEET='{"drone2": {"radius_m": 0.3}}'

Every service reports the description it uses in its status (`robot_descriptions`); the gateway
says so in one sentence where two services of one robot disagree (`disagreement`).
"""

import json
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

Positive = Annotated[float, Field(gt=0)]
BODY_CLEARING_FACTOR = 1.5  # by default the mapper clears 1.5 r around the body centre: its inflation layer


class RobotDescription(BaseModel):
    """One robot's body and limits (world units: metres, seconds)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    radius_m: Positive = Field(0.1, description="the sphere the planner keeps from every mapped surface")
    body_clearing_radius_m: Annotated[float, Field(ge=0)] | None = Field(
        None, description="the volume the mapper marks free around the body at every pose (0: off); "
        f"none: {BODY_CLEARING_FACTOR} x radius_m"
    )
    body_centre_in_camera_m: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="body-from-camera: the body centre in the camera frame (x right, y down, z ahead)"
    )
    v_max_mps: Positive = Field(1.0, description="the speed trajectories are timed under")
    a_max_mps2: Positive = Field(1.0, description="the acceleration trajectories are timed under")

    @model_validator(mode="after")
    def _clearing_default(self) -> "RobotDescription":
        if self.body_clearing_radius_m is None:
            object.__setattr__(self, "body_clearing_radius_m", round(BODY_CLEARING_FACTOR * self.radius_m, 6))
        return self


class RobotFleet(BaseSettings):
    """The descriptions of every robot a process serves: ROBOT_* for all, ROBOT_FLEET for some."""

    model_config = SettingsConfigDict(env_prefix="ROBOT_", extra="ignore")

    radius_m: Positive = RobotDescription.model_fields["radius_m"].default
    body_clearing_radius_m: Annotated[float, Field(ge=0)] | None = None
    body_centre_in_camera_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    v_max_mps: Positive = RobotDescription.model_fields["v_max_mps"].default
    a_max_mps2: Positive = RobotDescription.model_fields["a_max_mps2"].default
    fleet: str = Field("{}", description="JSON: robot id -> the fields that differ from ROBOT_* for that robot")

    @model_validator(mode="after")
    def _fleet_parses(self) -> "RobotFleet":
        self.overrides()  # a typo fails at start, with its robot named
        return self

    def common(self) -> RobotDescription:
        return RobotDescription(**self.model_dump(exclude={"fleet"}))

    def overrides(self) -> dict[str, RobotDescription]:
        try:
            fleet = json.loads(self.fleet)
        except json.JSONDecodeError as exc:
            raise ValueError(f"ROBOT_FLEET is not JSON ({exc.msg}): give robot id -> fields") from None
        if not isinstance(fleet, dict) or not all(isinstance(v, dict) for v in fleet.values()):
            raise ValueError('ROBOT_FLEET must map robot ids to fields, e.g. {"robot2": {"radius_m": 0.2}}')
        common = self.common().model_dump(exclude={"body_clearing_radius_m"} if self.body_clearing_radius_m is None
                                          else set())  # fmt: skip
        try:
            return {robot: RobotDescription(**(common | fields)) for robot, fields in fleet.items()}
        except ValidationError as exc:
            raise ValueError(f"ROBOT_FLEET: {exc.errors()[0]['loc']}: {exc.errors()[0]['msg']}") from None

    def description_for(self, robot_id: str) -> RobotDescription:
        return self.overrides().get(robot_id) or self.common()


def disagreement(robot_id: str, descriptions: dict[str, dict]) -> str | None:
    """One sentence naming the services whose descriptions of robot_id differ, field by field;
    None when they agree. `descriptions`: service name -> RobotDescription fields."""
    if len(descriptions) < 2:
        return None
    names = sorted(descriptions)
    differing = sorted({f for n in names for f, v in descriptions[n].items() if descriptions[names[0]].get(f) != v})
    if not differing:
        return None
    parts = [f"{field}: " + ", ".join(f"{n} {descriptions[n].get(field)}" for n in names) for field in differing]
    return (f"the services describe robot {robot_id} differently ({'; '.join(parts)}); set ROBOT_* (or ROBOT_FLEET) "
            "the same for every service")  # fmt: skip
