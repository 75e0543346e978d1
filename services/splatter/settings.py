"""Splatter settings, from SPLATTER_* environment variables."""

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings
from liftnav.people_settings import PeopleSettings


class SplatterSettings(BaseSettings, PeopleSettings):  # people_labels, people_wait_ms
    model_config = SettingsConfigDict(env_prefix="SPLATTER_", env_nested_delimiter="__")

    robot_id: str = "robot1"
    zenoh: ZenohSettings = ZenohSettings()
    device: Literal["auto", "cpu", "cuda"] = Field("auto", description="auto: CUDA where torch finds a GPU")
    backend: Literal["auto", "torch", "numba", "gsplat"] = Field(
        "auto", description="the rasterizer: auto takes numba on a CPU, gsplat on CUDA when it is installed, else torch"
    )
    torch_threads: Annotated[int, Field(ge=1)] = 2
    downscale: Annotated[int, Field(ge=1, le=8)] = 2  # frames are trained at 1/downscale of their size
    window: Annotated[int, Field(ge=1)] = 8
    max_gaussians: Annotated[int, Field(ge=1000)] = 200_000
    iterations_per_keyframe: Annotated[int, Field(ge=0)] = 3
    keyframe_queue: Annotated[int, Field(ge=1)] = 64  # keyframes waiting for the optimiser; the oldest drops
    keyframe_translation_m: Annotated[float, Field(gt=0)] = 0.15
    keyframe_rotation_deg: Annotated[float, Field(gt=0)] = 12.0
    refine_while_idle: bool = True
    nice: Annotated[int, Field(ge=0, le=19)] = Field(
        10, description="on a CPU, lower the process's priority by this much: refinement takes what the mapper leaves"
    )
    cpu_share_while_streaming: Annotated[float, Field(ge=0, le=1)] = Field(
        0.0,  # measured: 1 halves the mapper's rate beside it; 0.25 left it no faster (bursts still overlap)
        description="on a CPU, the share of time the splatter works while frames arrive; 0: only in the stream's "
        "pauses, or when the keyframe queue has one free slot left (see liftnav bench splat)",
    )
    snapshot_path: Path | None = Field(None, description="the splat's .ply: reloaded at start, written on request")
