"""Map snapshots on disk: the TSDF, the planning grid's layers and metadata, written so that a
process killed mid-write never leaves a snapshot that blocks the restart.

    DIR/snapshot-<n>/{tsdf.npz, grid.npz, meta.json}   complete snapshots (the two newest kept)
    DIR/LATEST                                         the name of the newest complete one
    DIR/.tmp-<pid>-<n>/                                one being written; ignored and swept

A snapshot is written into a temporary directory, fsynced, renamed into place, and only then is
LATEST replaced (write to a temporary file, fsync, rename): every step leaves either the old or
the new snapshot complete.
"""

import json
import logging
import os
import shutil
from dataclasses import asdict
from pathlib import Path

import numpy as np

from services.mapper.mapping import Mapper
from services.mapper.tsdf import TsdfMap

log = logging.getLogger(__name__)
GRID_LAYERS = ("tsdf_occupied", "tsdf_free", "carved_free", "states", "distance_m")


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def save_snapshot(directory: Path, mapper: Mapper, *, map_version: int) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    number = _latest_number(directory) + 1
    tmp = directory / f".tmp-{os.getpid()}-{number}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    mapper.tsdf.save(tmp / "tsdf.npz")
    grid = mapper.grid
    np.savez(tmp / "grid.npz", **{name: getattr(grid, name) for name in GRID_LAYERS})
    meta = {
        "map_version": map_version,
        "frames_integrated": mapper.frames_integrated,
        "tsdf": asdict(mapper.tsdf.params) | {"device": None, "block_count": None},
        "grid": {
            "origin_m": grid.origin_m.tolist(),
            "shape": list(grid.shape),
            "cell_size_m": grid.cell_size_m,
            "unknown_is_occupied": grid.unknown_is_occupied,
            "max_distance_m": grid.max_distance_m,
        },
    }
    (tmp / "meta.json").write_text(json.dumps(meta, indent=2))
    for name in ("tsdf.npz", "grid.npz", "meta.json"):
        with open(tmp / name, "rb") as f:
            os.fsync(f.fileno())
    final = directory / f"snapshot-{number}"
    os.rename(tmp, final)
    _fsync_dir(directory)
    _write_atomic(directory / "LATEST", final.name)
    for old in sorted(directory.glob("snapshot-*"), key=lambda p: int(p.name.split("-")[1]))[:-2]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def _latest_number(directory: Path) -> int:
    numbers = [int(p.name.split("-")[1]) for p in directory.glob("snapshot-*") if p.name.split("-")[1].isdigit()]
    return max(numbers, default=0)


def load_snapshot(directory: Path, mapper: Mapper) -> int | None:
    """Restores the newest complete snapshot into mapper; returns its map version, or None when
    there is none. A snapshot made with other map settings is refused with ValueError."""
    latest = directory / "LATEST"
    if not latest.is_file():
        return None
    for stale in directory.glob(".tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)
    snapshot = directory / latest.read_text().strip()
    meta = json.loads((snapshot / "meta.json").read_text())
    params = mapper.tsdf.params
    wanted = asdict(params) | {"device": None, "block_count": None}
    grid = mapper.grid
    if (
        meta["tsdf"] != wanted
        or meta["grid"]["shape"] != list(grid.shape)
        or not np.allclose(meta["grid"]["origin_m"], grid.origin_m)
        or meta["grid"]["cell_size_m"] != grid.cell_size_m
    ):
        raise ValueError(
            f"the snapshot {snapshot} was made with other map settings ({meta['tsdf']}, grid "
            f"{meta['grid']}); move it away or start with the same settings"
        )
    mapper.tsdf = TsdfMap.load(snapshot / "tsdf.npz", params)
    with np.load(snapshot / "grid.npz") as layers:
        for name in GRID_LAYERS:
            getattr(grid, name)[...] = layers[name]
    grid.restore_known_box()
    mapper.frames_integrated = meta["frames_integrated"]
    log.info("resumed the map from %s (version %d, %d frames)", snapshot, meta["map_version"], mapper.frames_integrated)
    return meta["map_version"]
