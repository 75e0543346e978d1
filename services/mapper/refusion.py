"""A map fused again from its keyframes at corrected poses (issue 35; keyframes.py): a new
Mapper, built apart from the one the planner is served from, and swapped in whole once it is
complete (service.py), so that no follower ever sees a half-moved map."""

import time
from collections.abc import Callable
from dataclasses import dataclass

from services.mapper.keyframes import Keyframe
from services.mapper.mapping import Mapper


@dataclass(frozen=True)
class Refused:
    mapper: Mapper
    keyframes: int
    seconds: float


def refuse(new_mapper: Callable[[], Mapper], keyframes: list[Keyframe]) -> Refused:
    """Each keyframe fused, its body's space cleared and its rays carved, in order, into a fresh
    map; its planning grid brought up to date."""
    started = time.perf_counter()
    mapper = new_mapper()
    for keyframe in keyframes:
        depth, pose = keyframe.depth(), keyframe.world_from_camera
        mapper.integrate_frame(depth, keyframe.depth_scale_per_m, keyframe.camera_matrix, pose,
                               color_rgb=keyframe.color())  # fmt: skip
        mapper.clear_body(pose)
        mapper.carve(depth, keyframe.depth_scale_per_m, keyframe.camera_matrix, pose)
    mapper.update_grid()
    return Refused(mapper, len(keyframes), time.perf_counter() - started)
