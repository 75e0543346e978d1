"""Detector settings, from DETECTOR_* environment variables."""

from typing import Annotated, Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus import ZenohSettings
from services.detector.sim_backend import COCO_NAVIGATION_LABELS


class DetectorSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="DETECTOR_", env_nested_delimiter="__")

    robots: str = Field("*", description="robot namespace to serve; '*' serves every robot")
    zenoh: ZenohSettings = ZenohSettings()
    backend: Literal["sim"] = "sim"
    labels: tuple[str, ...] = COCO_NAVIGATION_LABELS
    min_area_px: Annotated[int, Field(ge=1)] = 150
    frame_queue: Annotated[int, Field(ge=1)] = 4
