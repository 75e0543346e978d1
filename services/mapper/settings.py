"""Mapper settings, from MAPPER_* environment variables (nested: MAPPER_ZENOH__CONNECT='[...]')."""

from pathlib import Path
from typing import Annotated

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings

Positive = Annotated[float, Field(gt=0)]


class MapperSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="MAPPER_", env_nested_delimiter="__")

    robot_id: str = "robot1"
    zenoh: ZenohSettings = ZenohSettings()
    device: str = Field("CPU:0", pattern=r"^(CPU|CUDA):\d+$", description="Open3D device")
    voxel_size_m: Positive = 0.02
    block_resolution: Annotated[int, Field(ge=4, le=32)] = 5  # 0.1 m blocks hug the band: 25% faster than 10
    block_count: Annotated[int, Field(ge=1000)] = 150000
    trunc_voxel_multiplier: Positive = 4.0  # 8 cm at 2 cm: the projective TSDF's error grows with the band
    depth_max_m: Positive = 6.0
    integrate_color: bool = True
    planning_cell_m: Positive = 0.05
    bounds_min_m: tuple[float, float, float] = (-10.0, -10.0, -1.0)
    bounds_max_m: tuple[float, float, float] = (10.0, 10.0, 4.0)
    unknown_is_occupied: bool = True
    max_distance_m: Annotated[float, Field(gt=0, le=65.0)] = 1.0
    carve_rays_per_row: Annotated[int, Field(ge=8)] = 80
    robot_body_radius_m: Annotated[float, Field(ge=0)] = Field(
        0.15, description="the body volume cleared at every pose (1.5 x the planner's 0.1 m radius); 0: off"
    )
    body_centre_in_camera_m: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="body-from-camera: the body centre in the camera frame (x right, y down, z ahead)"
    )
    body_trail_max_step_m: Annotated[float, Field(ge=0)] = 0.5  # a longer step between poses is a jump, not travel
    carve_rate_hz: Positive = 3.0  # by frame stamps: every 10th frame at 30 frames/s
    publish_rate_hz: Positive = 2.0
    fused_depth_every_n: Annotated[int, Field(ge=1)] = 1
    fused_depth_stride_px: Annotated[int, Field(ge=1, le=8)] = 2  # a ray per 2 x 2 pixels: 55 -> 25 ms at 640 x 480
    frame_queue: Annotated[int, Field(ge=1)] = 4
    recent_frames: Annotated[int, Field(ge=1)] = 64
    snapshot_dir: Path | None = Field(None, description="where snapshots go; none: no snapshots")
    snapshot_interval_s: Annotated[float, Field(ge=0)] = 60.0

    def tsdf_params(self):
        """The TSDF's parameters among these settings."""
        from services.mapper.tsdf import TsdfParams

        return TsdfParams(
            voxel_size_m=self.voxel_size_m,
            block_resolution=self.block_resolution,
            block_count=self.block_count,
            trunc_voxel_multiplier=self.trunc_voxel_multiplier,
            depth_max_m=self.depth_max_m,
            integrate_color=self.integrate_color,
            device=self.device,
        )

    @model_validator(mode="after")
    def _check(self) -> "MapperSettings":
        if any(hi <= lo for lo, hi in zip(self.bounds_min_m, self.bounds_max_m)):
            raise ValueError("bounds_max_m must exceed bounds_min_m on every axis")
        cells = self.voxel_size_m * self.block_resolution / self.planning_cell_m
        if abs(cells - round(cells)) > 1e-6:
            raise ValueError("voxel_size_m * block_resolution must be a multiple of planning_cell_m")
        return self
