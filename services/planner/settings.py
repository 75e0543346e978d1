"""Planner settings, from PLANNER_* environment variables."""

from typing import Annotated, Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings
from liftnav.robot_description import RobotFleet

Positive = Annotated[float, Field(gt=0)]


class PlannerSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PLANNER_", env_nested_delimiter="__")

    robots: str = Field(
        "*",
        description="the robots to serve: '*' for every robot, or robot ids separated by commas (a shard of the "
        "fleet: several planners each serve their own robots; README 'More planners')",
    )

    @field_validator("robots")
    @classmethod
    def _robot_list(cls, value: str) -> str:
        ids = [r.strip() for r in value.split(",")]
        if not all(ids) or ("*" in ids and len(ids) > 1):
            raise ValueError(f"robots must be '*' or robot ids separated by commas, got {value!r}")
        return ",".join(ids)

    def robot_keys(self) -> list[str]:
        """The robot namespaces to subscribe to and serve (['*'] for all)."""
        return self.robots.split(",")

    zenoh: ZenohSettings = ZenohSettings()
    robot: RobotFleet = Field(default_factory=RobotFleet, description="the robots' bodies and limits (ROBOT_*)")
    profile: Literal["fast", "fast-sums", "paper", "astar-seed"] = Field(
        "fast",
        description="fast: the B-spline optimiser made fast (default); fast-sums: fast before its cost became "
        "integrals over the curve (issue 37); paper: the paper's Adam/autograd configuration; astar-seed: the A* "
        "path only",
    )
    max_planning_s: Annotated[float, Field(gt=0, le=60)] = Field(
        2.0, description="time budget per query; a request's own timeout_s can only shorten it"
    )
    torch_threads: Annotated[int, Field(ge=1)] = 1
    inflation_factor: Annotated[float, Field(ge=1.0)] = 1.5
    max_projection_m: Positive = 1.0
    approach_max_m: Positive = 1.5
    output_spacing_m: Positive = 0.05
    max_queued_queries: Annotated[int, Field(ge=1)] = Field(
        16, description="queries waiting beyond this are answered `busy` at once (the gateway's 429)"
    )
