"""State on disk that cannot stop a service: a file that cannot be read is moved aside and the
service starts fresh, with one log sentence naming both paths (a corrupted registry made
the lifter exit with `sqlite3.DatabaseError: file is not a database`, and `liftnav up` with it).

A file moved aside keeps its bytes, `<name>.<why>-<UTC time>` beside it (`corrupt`, or
`other-settings` for a map snapshot made with other map settings; SQLite's `-wal` / `-shm`
companions with it), for a person to inspect or restore."""

import logging
import shutil
import sqlite3
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

log = logging.getLogger(__name__)
T = TypeVar("T")
UNREADABLE = (sqlite3.DatabaseError, ValueError, KeyError, OSError)  # corrupt, truncated, not what it should be


def set_aside(path: Path, why: str = "corrupt") -> Path:
    """Moves path (file or folder; SQLite companions too) to path.<why>-<UTC time>; the new path."""
    path = Path(path)
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    target = path.with_name(f"{path.name}.{why}-{stamp}")
    n = 1
    while target.exists():
        n += 1
        target = path.with_name(f"{path.name}.{why}-{stamp}-{n}")
    shutil.move(str(path), str(target))
    for suffix in ("-wal", "-shm"):
        companion = path.with_name(path.name + suffix)
        if companion.exists():
            shutil.move(str(companion), str(target.with_name(target.name + suffix)))
    return target


def load_or_set_aside(path: Path, load: Callable[[Path], T], *, what: str) -> tuple[T, Path | None]:
    """load(path), or, when path exists and cannot be read, load(path) again after moving it aside.
    Returns the result and where the unreadable file went (None when it was fine)."""
    try:
        return load(path), None
    except UNREADABLE as exc:
        # A locked or unopenable database (another process holds it, a read-only folder) is not a
        # damaged one: nothing is moved, the error stands.
        if not Path(path).exists() or isinstance(exc, sqlite3.OperationalError):
            raise
        moved = set_aside(path)
        log.error(
            "the %s %s could not be read (%s: %s); moved it aside to %s and started an empty one",
            what,
            path,
            type(exc).__name__,
            exc,
            moved,
        )
        return load(path), moved


class WriteHealth:
    """How a service's writes to one place go: the last failure (None once a write succeeds
    again) and how many failed, for its status; the log says when writing stops and when it works
    again (not at every failed retry). The caller keeps serving from memory and retries."""

    def __init__(self, what: str, path: Path | None) -> None:
        self.what, self.path = what, path
        self.error: str | None = None
        self.failures = 0

    def failed(self, exc: BaseException) -> None:
        if self.error is None:
            log.error("could not write the %s to %s (%s); serving from memory and retrying", self.what, self.path, exc)
        self.error, self.failures = f"{type(exc).__name__}: {exc}", self.failures + 1

    def succeeded(self) -> None:
        if self.error is not None:
            log.info("the %s is written to %s again", self.what, self.path)
        self.error = None
