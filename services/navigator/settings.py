"""Navigator settings, from NAVIGATOR_* environment variables; the mission rules nested in them
(NAVIGATOR_MISSION__CHECK_INTERVAL_S=0.5, ...)."""

from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings

Positive = Annotated[float, Field(gt=0)]


class MissionParams(BaseModel):
    """How the navigator keeps a goal going after its first leg."""

    check_interval_s: Positive = Field(0.25, description="goals under way are checked against new maps this often")
    target_moved_m: Positive = Field(0.3, description="a target whose newer lift moved farther is replanned for")
    min_replan_interval_s: Positive = Field(0.5, description="no goal is replanned more often")
    max_replans: Annotated[int, Field(ge=1)] = Field(30, description="a goal replanned more often fails (replan_limit)")
    explore_band_m: Positive = Field(
        0.5, description="exploring looks for frontiers this far below and above the robot's mean height"
    )
    stalled_legs: Annotated[int, Field(ge=1)] = Field(
        8, description="exploring stops (not_found) when the last this many frontiers added less than stalled_share"
    )
    stalled_share: Annotated[float, Field(gt=0, lt=1)] = Field(0.02, description="of the volume explored")
    silent_robot_s: Positive = Field(15.0, description="an exploring robot silent this long fails its goal")
    flown_spacing_m: Positive = Field(0.1, description="the flown path is kept this densely")
    passed_window: Annotated[int, Field(ge=2)] = Field(
        150, description="trajectory points (2-5 cm apart) searched ahead for where the robot is"
    )
    blocked_hold_s: Positive = Field(
        5.0,
        description="a replan under way that finds the robot within its radius of a surface (one newly seen, a "
        "person come near) holds the robot and tries again on each newer map for this long before the goal fails "
        "start_blocked",
    )
    brake_wait_s: Positive = Field(
        3.0, description="a replaced goal's robot brakes from v_max within v_max / a_max; poses lag"
    )


class NavigatorSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="NAVIGATOR_", env_nested_delimiter="__")

    zenoh: ZenohSettings = ZenohSettings()
    plan_timeout_s: Annotated[float, Field(gt=0, le=60)] = Field(
        15.0, description="a plan query's time, the planner's wait for a map that has fused the robot's pose included"
    )
    check_timeout_s: Annotated[float, Field(gt=0, le=10)] = 1.0
    max_goals: Annotated[int, Field(ge=1)] = Field(1000, description="goal records kept; the oldest go first")
    goals_path: Path | None = Field(None, description="SQLite file the goal records persist in; none: memory only")
    workers: Annotated[int, Field(ge=1, le=64)] = Field(4, description="new goals and cancels handled at once")
    mission: MissionParams = MissionParams()
