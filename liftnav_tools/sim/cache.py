"""Rendered worlds cached on disk, so `liftnav up --world demo` renders once."""

import json
import os
import re
from pathlib import Path

from liftnav_tools.sim.export import export_world
from liftnav_tools.sim.world import World
from liftnav_tools.sim.worlds import build_world


def cache_root() -> Path:
    return Path(os.environ.get("LIFTNAV_CACHE", Path.home() / ".cache" / "liftnav"))


def _world(world: World | str) -> World:
    return build_world(world) if isinstance(world, str) else world


def rendered_world(
    world: World | str, *, n_frames: int | None = None, width_px: int = 320, height_px: int = 240
) -> Path:
    """The dataset directory of a world (a name, a world folder or a World), rendering it when
    not cached yet (n_frames: the world's own default when None)."""
    world = _world(world)
    n_frames = n_frames or world.camera_frames
    label = re.sub(r"[^A-Za-z0-9_.-]+", "-", world.name)
    directory = cache_root() / "worlds" / f"{label}-{world.fingerprint()}-{width_px}x{height_px}-{n_frames}"
    marker = directory / ".complete"
    if not marker.exists():
        export_world(world, directory, n_frames=n_frames, width_px=width_px, height_px=height_px)
        marker.touch()  # last, so an interrupted render is redone
    return directory


def world_service_env(world: World | str) -> dict[str, dict[str, str]]:
    """Mapper bounds that fit a world, so its planning grid stays small."""
    lo, hi = _world(world).bounds_m()
    return {
        "mapper": {
            "MAPPER_BOUNDS_MIN_M": json.dumps([round(float(v) - 0.4, 3) for v in lo]),
            "MAPPER_BOUNDS_MAX_M": json.dumps([round(float(v) + 0.4, 3) for v in hi]),
        }
    }
