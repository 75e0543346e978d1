"""Where `liftnav up` keeps state: a folder per robot and per source, so that one world's map,
objects and goals are never served for another.

    out/state/robot1/world-demo-71569cbb97/      the robot's map snapshots, registry, splat
    out/state/robot1/dataset-office-3f2a9c01d4/  the same robot on a recording
    out/state/robot1/ros2-robot/                  the robot itself, live over ROS 2
    out/state/fleet-5c0e2b7a91/                   a fleet's shared records (the navigator's goals)

A source's key names its kind and name and a hash of what it is: a world's geometry and camera
path (World.fingerprint: a re-exported world folder that changed is a new source), a recording's
resolved path with its size and modification time (two recordings of one size differ by path;
a recording rewritten in place is a new one). A live ROS 2 robot's state is its robot's: what it
maps is the room it is in, run after run, whatever router it is reached at. One robot's shared
records live in its own folder.

State an older LiftNav left at the top of the folder (`mapper-robot1/`, `registry-robot1.sqlite`,
`goals.sqlite`, from before these folders) belongs to no known source: it is moved, whole, into
`set-aside-<UTC time>/` beside them, and a sentence says so. Nothing here deletes anything.
"""

import hashlib
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

# what the services wrote at the top of the state folder before it was split by source
LEGACY_NAMES = re.compile(r"^(mapper-.+|registry-.+\.sqlite(-wal|-shm)?|goals\.sqlite(-wal|-shm)?|splat-.+\.ply)$")


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-")[:40] or "unnamed"


def world_key(world) -> str:
    """A world's (built-in or folder): its name and geometry."""
    return f"world-{_slug(world.name)}-{world.fingerprint()}"


LIVE_ROBOT_KEY = "ros2-robot"  # a live ROS 2 robot's: the robot's own (its folder is root/<robot>/ros2-robot)


def recording_key(path: Path) -> str:
    """A recording's (a dataset folder or a bag file): its name, where it is, its size and age."""
    path = Path(path).resolve()
    if path.is_file():
        size, mtime_ns = path.stat().st_size, path.stat().st_mtime_ns
    else:  # a folder of frames: its files' total size, its newest file's age
        stats = [p.stat() for p in path.rglob("*") if p.is_file()]
        size, mtime_ns = sum(s.st_size for s in stats), max((s.st_mtime_ns for s in stats), default=0)
    digest = hashlib.sha256(f"{path}\0{size}\0{mtime_ns}".encode()).hexdigest()[:10]
    kind = "bag" if path.is_file() or (path / "metadata.yaml").is_file() else "dataset"
    return f"{kind}-{_slug(path.stem)}-{digest}"


@dataclass(frozen=True)
class StateLayout:
    """shared: the folder of the services that serve the whole fleet; by_robot: each robot's own."""

    shared: Path
    by_robot: dict[str, Path]


def state_layout(root: Path, sources: dict[str, str]) -> StateLayout:
    """The folders under root for robots and their source keys ({robot: key})."""
    root = Path(root)
    by_robot = {robot: root / robot / key for robot, key in sources.items()}
    if len(by_robot) == 1:
        return StateLayout(shared=next(iter(by_robot.values())), by_robot=by_robot)
    fleet = "\n".join(f"{robot}={key}" for robot, key in sorted(sources.items()))
    return StateLayout(shared=root / f"fleet-{hashlib.sha256(fleet.encode()).hexdigest()[:10]}", by_robot=by_robot)


def set_aside_legacy(root: Path) -> Path | None:
    """Moves what an older LiftNav wrote at the top of root into root/set-aside-<UTC time>/; that
    folder, or None when there was nothing."""
    root = Path(root)
    legacy = sorted(p for p in root.iterdir() if LEGACY_NAMES.match(p.name)) if root.is_dir() else []
    if not legacy:
        return None
    target = root / f"set-aside-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
    target.mkdir()
    for path in legacy:
        shutil.move(str(path), str(target / path.name))
    return target


def describe(folder: Path, source: str) -> str:
    """What a robot's folder holds, in a sentence: what will be resumed, or that it starts fresh."""
    held = []
    snapshots = [p for p in folder.glob("mapper-*/snapshot-*") if p.name.split("-", 1)[1].isdigit()]  # not set aside
    if snapshots:
        newest = max(p.stat().st_mtime for p in snapshots)
        held.append(f"its map (saved {time.strftime('%Y-%m-%d %H:%M', time.localtime(newest))})")
    if any(folder.glob("registry-*.sqlite")):
        held.append("its objects")
    if (folder / "goals.sqlite").is_file():
        held.append("its goal records")
    if any(folder.glob("splat-*.ply")):
        held.append("its splat")
    if not held:
        return f"starting fresh for {source} in {folder} (nothing saved for it yet)"
    return f"resuming {', '.join(held)} for {source} from {folder}"
