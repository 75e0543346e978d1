"""Map snapshots on disk: the TSDF, the planning grid's layers and metadata, written so that a
process killed mid-write never leaves a snapshot that blocks the restart.

    DIR/snapshot-<n>/{tsdf.npz, grid.npz, meta.json}   complete snapshots (the two newest kept)
    DIR/LATEST                                         the name of the newest complete one
    DIR/.tmp-<pid>-<n>/                                one being written; ignored and swept
    DIR/snapshot-<n>.corrupt-<time>/                    one that could not be read, moved aside

A snapshot is written into a temporary directory, fsynced, renamed into place, and only then is
LATEST replaced (write to a temporary file, fsync, rename): every step leaves either the old or
the new snapshot complete. A snapshot damaged all the same (a disk error, a person) is moved
aside when loading and the one before it resumed: bad state on disk never stops the mapper.
"""

import errno
import json
import logging
import os
import shutil
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from liftnav.state_files import UNREADABLE, set_aside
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
    """Writes a snapshot; OSError when it cannot (disk full, read-only), with nothing left behind.
    Free space is checked first: Open3D aborts the process when a write fails inside it."""
    directory.mkdir(parents=True, exist_ok=True)
    grid = mapper.grid
    need = mapper.tsdf.saved_size_bytes() + sum(getattr(grid, name).nbytes for name in GRID_LAYERS) + 1_000_000
    free = shutil.disk_usage(directory).free
    if free < 1.2 * need:
        raise OSError(
            errno.ENOSPC, f"{directory} has {free / 1e6:.1f} MB free, a snapshot needs about {need / 1e6:.1f} MB"
        )
    number = _latest_number(directory) + 1
    tmp = directory / f".tmp-{os.getpid()}-{number}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        return _write(directory, tmp, number, mapper, map_version)
    except (OSError, RuntimeError) as exc:  # Open3D raises RuntimeError for what it could not write
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            raise
        raise OSError(errno.EIO, f"the snapshot could not be written to {directory}: {exc}") from exc


def _write(directory: Path, tmp: Path, number: int, mapper: Mapper, map_version: int) -> Path:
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
    for old in _numbered(directory)[2:]:  # the two newest kept (set-aside ones are a person's to remove)
        shutil.rmtree(old, ignore_errors=True)
    return final


def _numbered(directory: Path) -> list[Path]:
    """The snapshot-<n> folders, newest first (not the ones set aside)."""
    numbered = [p for p in directory.glob("snapshot-*") if p.is_dir() and p.name.split("-", 1)[1].isdigit()]
    return sorted(numbered, key=lambda p: int(p.name.split("-", 1)[1]), reverse=True)


def _latest_number(directory: Path) -> int:
    numbered = _numbered(directory)
    return int(numbered[0].name.split("-", 1)[1]) if numbered else 0


class SnapshotMismatch(ValueError):
    """A readable snapshot made with other map settings: not corrupt, and not silently replaced."""


# What a damaged snapshot raises: truncated or garbled files (Open3D's RuntimeError, numpy's zip
# and pickle errors), missing ones, bad JSON or keys.
UNREADABLE_SNAPSHOT = (*UNREADABLE, RuntimeError, zipfile.BadZipFile, EOFError)


@dataclass
class Resumed:
    version: int | None = None  # the map version resumed, None: an empty map
    set_aside: list[Path] = field(default_factory=list)  # unreadable snapshots moved aside


def load_snapshot(directory: Path, mapper: Mapper) -> Resumed:
    """Restores the newest readable snapshot into mapper. A snapshot that cannot be read is moved
    aside (snapshot-<n>.corrupt-<time>), one made with other map settings too
    (snapshot-<n>.other-settings-<time>: a map of another voxel size or extent would not fit this
    one), each with one log sentence naming both paths, and the one before it is tried, then an
    empty map; temporaries of killed writers are swept first. Nothing is deleted."""
    directory = Path(directory)
    for stale in directory.glob(".tmp-*"):  # snapshots whose writer was killed
        shutil.rmtree(stale, ignore_errors=True)
    for stale in directory.glob(".LATEST.tmp-*"):  # and half-written LATEST files
        stale.unlink(missing_ok=True)
    resumed = Resumed()
    for snapshot in _candidates(directory):
        try:
            resumed.version = _load_one(snapshot, mapper)
            return resumed
        except SnapshotMismatch as exc:
            moved = set_aside(snapshot, why="other-settings")
            resumed.set_aside.append(moved)
            log.error("%s; moved it aside to %s and trying the one before it", exc, moved)
        except UNREADABLE_SNAPSHOT as exc:
            moved = set_aside(snapshot)
            resumed.set_aside.append(moved)
            log.error(
                "the map snapshot %s could not be read (%s: %s); moved it aside to %s and trying the one before it",
                snapshot,
                type(exc).__name__,
                str(exc).strip().splitlines()[-1] if str(exc).strip() else "",
                moved,
            )
    if resumed.set_aside:
        log.error("no map snapshot of %s fits these settings: starting with an empty map", directory)
    return resumed


def _candidates(directory: Path) -> list[Path]:
    """Complete snapshots, the one LATEST names first, then the others newest first."""
    ordered = _numbered(directory)
    latest = directory / "LATEST"
    named = directory / latest.read_text().strip() if latest.is_file() else None
    if named is not None and named in ordered:
        ordered.remove(named)
        ordered.insert(0, named)
    return ordered


def _load_one(snapshot: Path, mapper: Mapper) -> int:
    """Reads and checks the whole snapshot first, then swaps it into mapper (so a bad file leaves
    the mapper as it was); its map version."""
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
        raise SnapshotMismatch(
            f"the map snapshot {snapshot} was made with other map settings ({meta['tsdf']}, grid "
            f"{meta['grid']}) than these ({wanted}, grid shape {list(grid.shape)}, origin "
            f"{np.round(grid.origin_m, 3).tolist()} m, cell {grid.cell_size_m} m)"
        )
    version, frames = int(meta["map_version"]), int(meta["frames_integrated"])
    with np.load(snapshot / "grid.npz") as stored:
        layers = {name: stored[name] for name in GRID_LAYERS}
    for name, layer in layers.items():
        if layer.shape != getattr(grid, name).shape:
            raise ValueError(f"its {name} layer is {layer.shape}, the grid {getattr(grid, name).shape}")
    tsdf = TsdfMap.load(snapshot / "tsdf.npz", params)
    mapper.tsdf = tsdf
    for name, layer in layers.items():
        getattr(grid, name)[...] = layer
    grid.restore_known_box()
    mapper.frames_integrated = frames
    log.info("resumed the map from %s (version %d, %d frames)", snapshot, version, frames)
    return version
