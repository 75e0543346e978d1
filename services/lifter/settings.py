"""Lifter settings, from LIFTER_* environment variables."""

from pathlib import Path
from typing import Annotated

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings


class LifterSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="LIFTER_", env_nested_delimiter="__")

    robot_id: str = "robot1"
    registry_path: Path | None = Field(None, description="SQLite file of the registry; none: kept in memory only")
    zenoh: ZenohSettings = ZenohSettings()
    dbscan_eps_m: Annotated[float, Field(gt=0)] = 0.3
    dbscan_min_samples: Annotated[int, Field(ge=1)] = 3
    max_points_per_label: Annotated[int, Field(ge=10)] = 2000
    match_radius_m: Annotated[float, Field(gt=0)] = 0.75
    min_views: Annotated[int, Field(ge=1, description="camera positions an object must be seen from")] = 2
    min_looks: Annotated[int, Field(ge=0, description="frames that should have shown it before it is judged")] = 4
    min_support: Annotated[float, Field(ge=0, le=1, description="its detection ratio over those frames")] = 0.4
    min_pixels: Annotated[int, Field(ge=1)] = 10
    max_pending_frames: Annotated[int, Field(ge=1)] = 32
