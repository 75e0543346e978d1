"""Rendered worlds cached on disk, so `liftnav up --world demo` renders once."""

import json
import os
from pathlib import Path

from liftnav.sim.export import export_world
from liftnav.sim.worlds import build_world


def cache_root() -> Path:
    return Path(os.environ.get("LIFTNAV_CACHE", Path.home() / ".cache" / "liftnav"))


def rendered_world(name: str, *, n_frames: int | None = None, width_px: int = 320, height_px: int = 240) -> Path:
    """The dataset directory of a built-in or procedural world, rendering it when not cached yet
    (n_frames: the world's own default when None)."""
    world = build_world(name)
    n_frames = n_frames or world.camera_frames
    label = name.replace(":", "-")
    directory = cache_root() / "worlds" / f"{label}-{world.fingerprint()}-{width_px}x{height_px}-{n_frames}"
    marker = directory / ".complete"
    if not marker.exists():
        export_world(world, directory, n_frames=n_frames, width_px=width_px, height_px=height_px)
        marker.touch()  # last, so an interrupted render is redone
    return directory


def world_service_env(world_name: str) -> dict[str, dict[str, str]]:
    """Mapper bounds that fit a built-in world, so its planning grid stays small."""
    size = build_world(world_name).size_m
    return {
        "mapper": {
            "MAPPER_BOUNDS_MIN_M": json.dumps([-0.4, -0.4, -0.4]),
            "MAPPER_BOUNDS_MAX_M": json.dumps([s + 0.4 for s in size]),
        }
    }
