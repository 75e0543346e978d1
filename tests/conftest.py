"""Shared fixtures: a rendered demo world (once per session) and a small synthetic room; a hang
watchdog for every test."""

import faulthandler
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from filelock import FileLock

from liftnav_tools.sim.export import export_world
from liftnav_tools.sim.worlds import build_world

# The gateways the tests start (every stack's) do not load the phrase model: its import takes a
# core for 15-35 s on this 2-core machine beside the other services. test_goal_phrases.py loads it.
os.environ.setdefault("GATEWAY_PHRASE_MODEL", "false")

# Two workers share two cores with the stacks they start, so every process of the run computes on
# one thread per pool (numba's and torch's OpenMP pools, Open3D's): a pool's threads spin-wait for
# a core another process holds. The splat-training test took 7 s alone and 66 s in the suite with
# the pools at two threads; beside one busy core, 22 s with them, 9.5 s without. Set before numba
# or torch is imported (they read these once) and inherited by every service a test starts.
for _pool in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_pool, "1")

# Recordings made by real sensors (shared/data/real beside the repository, as CI lays it out):
# inputs nobody on this project made. LIFTNAV_REAL_DATA names them elsewhere.
REAL_DATA = Path(os.environ.get("LIFTNAV_REAL_DATA", Path(__file__).resolve().parents[1].parent / "shared/data/real"))

# past pytest-timeout's 300 s: only a test that its signal could not stop reaches this
HANG_S = float(os.environ.get("LIFTNAV_TEST_HANG_S", 420))
_stderr_copy = None


def pytest_configure(config):
    """The watchdog writes to a copy of stderr taken before pytest captures it."""
    global _stderr_copy
    _stderr_copy = os.fdopen(os.dup(sys.stderr.fileno()), "w")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """A test stuck inside native code (a deadlock in a binding, where pytest-timeout's SIGALRM
    handler never runs) would hang the run until CI's limit: faulthandler's own C thread prints
    every thread's Python stack after HANG_S and ends the process, so xdist reports the test as
    crashed, the stacks above it, and goes on with a new worker. Armed around the whole protocol:
    the setup and teardown of session fixtures (a stack, a Zenoh session) are inside it."""
    marked = item.get_closest_marker("timeout")  # a test given longer than pytest-timeout's 300 s gets as long
    hang_s = max(HANG_S, float(marked.args[0]) + 120) if marked and marked.args else HANG_S
    faulthandler.dump_traceback_later(hang_s, exit=True, file=_stderr_copy)
    yield
    faulthandler.cancel_dump_traceback_later()


def pytest_unconfigure(config):
    """The same for the interpreter's exit (a Zenoh session left open with a callback subscriber
    keeps it from ending)."""
    faulthandler.dump_traceback_later(120, exit=True, file=_stderr_copy)


@pytest.fixture(scope="session")
def demo_world():
    return build_world("demo")


@pytest.fixture(scope="session")
def demo_dataset(tmp_path_factory, demo_world):
    """The demo world rendered at 320 x 240, 120 frames, in the Replica layout: once per run, in
    the directory the xdist workers share (the first renders, the other waits for it; 10 s of a
    core each), read only by the tests."""
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent  # the run's directory, above each worker's own
    directory = shared / "demo-dataset"
    with FileLock(shared / "demo-dataset.lock"):
        if not (directory / ".complete").exists():
            export_world(demo_world, directory, n_frames=120, show_progress=False)
            (directory / ".complete").touch()
    return directory


def box_room_states(shape=(60, 50, 30), pillar=True) -> np.ndarray:
    """A planning grid (MapSlices states) of a walled room, optionally with a pillar in the middle."""
    from liftnav.messages import MapSlices

    states = np.full(shape, MapSlices.FREE, np.uint8)
    states[[0, -1], :, :] = MapSlices.OCCUPIED
    states[:, [0, -1], :] = MapSlices.OCCUPIED
    states[:, :, [0, -1]] = MapSlices.OCCUPIED
    if pillar:
        states[25:35, 20:30, :] = MapSlices.OCCUPIED
    return states


def object_instance(**fields):
    """A lifted ObjectInstance (a tv at (1, 2, 3) unless fields say otherwise)."""
    from liftnav.messages import ObjectInstance

    defaults = dict(
        id=3,
        label="tv",
        centroid_world_m=(1, 2, 3),
        aabb_min_world_m=(0, 1, 2),
        aabb_max_world_m=(2, 3, 4),
        score=0.9,
        observations=5,
        first_seen_ns=1,
        last_seen_ns=2,
    )
    return ObjectInstance(**(defaults | fields))


@pytest.fixture
def small_disk(tmp_path):
    """A real 4 MB tmpfs at tmp_path/disk, with read_only(on) and fill() (benchmarks/tmpfs.py);
    skips where mounting is not allowed (not root, or no CAP_SYS_ADMIN)."""
    from benchmarks.tmpfs import Tmpfs

    with Tmpfs(tmp_path / "disk", size_mb=4) as disk:
        if not disk.mounted:
            pytest.skip(disk.why_not)
        yield disk


def pillar_object(**fields):
    """An object instance that is box_room_states()'s pillar (x 1.25-1.75, y 1.0-1.5 m, full height)."""
    box = dict(centroid_world_m=(1.5, 1.25, 0.75), aabb_min_world_m=(1.25, 1.0, 0.0), aabb_max_world_m=(1.75, 1.5, 1.5))
    return object_instance(**(box | fields))
