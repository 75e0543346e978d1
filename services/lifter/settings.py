"""Lifter settings, from LIFTER_* environment variables."""

from pathlib import Path
from typing import Annotated

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings
from services.lifter.registry_params import RegistryParams


class LifterSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="LIFTER_", env_nested_delimiter="__")

    robot_id: str = "robot1"
    registry_path: Path | None = Field(None, description="SQLite file of the registry; none: kept in memory only")
    zenoh: ZenohSettings = ZenohSettings()
    registry: RegistryParams = Field(default_factory=RegistryParams, description="the registry's rules")
    min_pixels: Annotated[int, Field(ge=1)] = 10
    people_labels: list[str] = Field(
        ["person"],
        description="classes that move on their own, never lifted: the mapper keeps them out of the map, so "
        "the fused depth under their boxes is what is behind them (MAPPER_PEOPLE_LABELS)",
    )
    max_pending_frames: Annotated[int, Field(ge=1)] = 32
