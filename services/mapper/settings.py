"""Mapper settings, from MAPPER_* environment variables (nested: MAPPER_ZENOH__CONNECT='[...]')."""

from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings
from liftnav.depth_range import DEPTH_MAX_M
from liftnav.people_settings import PeopleSettings
from liftnav.robot_description import RobotDescription, RobotFleet

Positive = Annotated[float, Field(gt=0)]
BLOCKS_PER_M2 = 1000.0  # fused 0.1 m blocks per m^2 of floor, measured on procedural floors (see README), + headroom
MIN_BLOCKS = 50_000


class MapperSettings(BaseSettings, PeopleSettings):  # people_labels, people_wait_ms
    model_config = SettingsConfigDict(env_prefix="MAPPER_", env_nested_delimiter="__")

    robot_id: str = "robot1"
    zenoh: ZenohSettings = ZenohSettings()
    device: str = Field("CPU:0", pattern=r"^(CPU|CUDA):\d+$", description="Open3D device")
    voxel_size_m: Positive = 0.02
    block_resolution: Annotated[int, Field(ge=4, le=32)] = 5  # 0.1 m blocks hug the band: 25% faster than 10
    block_count: Annotated[int, Field(ge=1000)] | None = Field(
        None, description="TSDF blocks the map is presized for; none: from the bounds' floor area (presized_blocks)"
    )
    trunc_voxel_multiplier: Positive = 4.0  # 8 cm at 2 cm: the projective TSDF's error grows with the band
    depth_max_m: Positive = DEPTH_MAX_M
    integrate_color: bool = True
    planning_cell_m: Positive = 0.05
    bounds_min_m: tuple[float, float, float] = (-10.0, -10.0, -1.0)
    bounds_max_m: tuple[float, float, float] = (10.0, 10.0, 4.0)
    unknown_is_occupied: bool = True
    max_distance_m: Annotated[float, Field(gt=0, le=65.0)] = 1.0
    carve_rays_per_row: Annotated[int, Field(ge=8)] = 80
    robot: RobotFleet = Field(
        default_factory=RobotFleet, description="the robot's body: the volume cleared at every pose (ROBOT_*)"
    )
    body_trail_max_step_m: Annotated[float, Field(ge=0)] = 0.5  # a longer step between poses is a jump, not travel
    carve_rate_hz: Positive = 3.0  # by frame stamps: every 10th frame at 30 frames/s
    clear_seen_through: bool = Field(
        True, description="clear what rays see through (a person fused, a chair moved) from the TSDF, at carve_rate_hz"
    )
    clear_rays_per_row: Annotated[int, Field(ge=8)] = 40
    publish_rate_hz: Positive = 2.0
    fused_depth_every_n: Annotated[int, Field(ge=1)] = 1
    fused_depth_stride_px: Annotated[int, Field(ge=1, le=8)] = 2  # a ray per 2 x 2 pixels: 55 -> 25 ms at 640 x 480
    frame_queue: Annotated[int, Field(ge=1)] = 4
    recent_frames: Annotated[int, Field(ge=1)] = 64
    keyframes_max: Annotated[int, Field(ge=2)] = Field(
        600, description="keyframes kept to fuse the map again when poses are corrected (thinned when full)"
    )
    keyframe_step_m: Positive = Field(0.15, description="a frame is a keyframe when the camera moved this far ...")
    keyframe_turn_deg: Positive = Field(15.0, description="... or turned this much since the last one")
    people_carry_ms: Annotated[float, Field(ge=0, le=5000)] = Field(
        300.0, description="a person detected this close in time is masked out of a frame too"
    )
    people_lookahead_ms: Annotated[float, Field(ge=0, le=5000)] = Field(
        200.0, description="with people about, a frame waits this long for the next frame's detections"
    )
    people_depth_gate_m: Positive = 0.6
    snapshot_dir: Path | None = Field(None, description="where snapshots go; none: no snapshots")
    snapshot_interval_s: Annotated[float, Field(ge=0)] = 60.0

    def presized_blocks(self) -> int:
        """Blocks for a map that fills the bounds' floor area: BLOCKS_PER_M2 (measured on floors at
        0.1 m blocks, with headroom) scaled to this block size, at least MIN_BLOCKS. Open3D doubles
        a full block store inside an integrate call, stalling that frame for seconds."""
        if self.block_count is not None:
            return self.block_count
        area_m2 = (self.bounds_max_m[0] - self.bounds_min_m[0]) * (self.bounds_max_m[1] - self.bounds_min_m[1])
        block_m = self.voxel_size_m * self.block_resolution
        return max(MIN_BLOCKS, int(np.ceil(BLOCKS_PER_M2 * area_m2 * (0.1 / block_m) ** 2)))

    def robot_description(self) -> RobotDescription:
        return self.robot.description_for(self.robot_id)

    def people_params(self):
        """How people are kept out of the map, among these settings."""
        from services.mapper.people import PeopleParams

        return PeopleParams(
            labels=tuple(self.people_labels),
            wait_s=self.people_wait_ms / 1000,
            carry_s=self.people_carry_ms / 1000,
            lookahead_s=self.people_lookahead_ms / 1000,
            depth_gate_m=self.people_depth_gate_m,
        )  # the margins and a person's speed: people.py's

    def keyframe_params(self):
        """The keyframe store's parameters among these settings."""
        from services.mapper.keyframes import KeyframeParams

        return KeyframeParams(max_keyframes=self.keyframes_max, min_step_m=self.keyframe_step_m,
                              min_turn_deg=self.keyframe_turn_deg)  # fmt: skip

    def tsdf_params(self):
        """The TSDF's parameters among these settings."""
        from services.mapper.tsdf import TsdfParams

        return TsdfParams(
            voxel_size_m=self.voxel_size_m,
            block_resolution=self.block_resolution,
            block_count=self.presized_blocks(),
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
