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
    # The sim backend's noise model (services/detector/sim_backend.py, SimNoise); all 0: exact.
    sim_miss_probability: Annotated[float, Field(ge=0, le=1)] = 0.1
    sim_box_jitter_px: Annotated[float, Field(ge=0)] = 3.0
    sim_mask_jitter_px: Annotated[int, Field(ge=0)] = 2
    sim_label_confusion_probability: Annotated[float, Field(ge=0, le=1)] = 0.03
    sim_false_positives_per_frame: Annotated[float, Field(ge=0)] = 0.05
    sim_seed: int = 0
    frame_queue: Annotated[int, Field(ge=1)] = 4
