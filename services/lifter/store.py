"""The object registry on disk (SQLite, WAL): objects and candidates as last committed with the
evidence weighed for them, the observation history clustering goes on from, the id counters and
the record of objects removed for lost support, and every object's changes (changes.py). Every
write is one transaction, so a lifter
killed at any moment restarts with every instance it had committed. A file written before the
evidence columns existed is given them (its objects stay confirmed)."""

import logging
import sqlite3
from pathlib import Path

import numpy as np

from liftnav.messages import MessageError, ObjectChange
from liftnav.state_files import load_or_set_aside
from services.lifter.changes import KEPT_PER_OBJECT
from services.lifter.lifting import Observation
from services.lifter.registry import Instance, ObjectRegistry

log = logging.getLogger(__name__)

SCHEMA = """
CREATE TABLE IF NOT EXISTS instances (
    id INTEGER PRIMARY KEY, label TEXT NOT NULL, centroid TEXT NOT NULL, aabb_min TEXT NOT NULL,
    aabb_max TEXT NOT NULL, score REAL NOT NULL, observations INTEGER NOT NULL,
    first_seen_ns INTEGER NOT NULL, last_seen_ns INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS observations (
    seq INTEGER PRIMARY KEY AUTOINCREMENT, label TEXT NOT NULL, score REAL NOT NULL,
    x REAL, y REAL, z REAL, min_x REAL, min_y REAL, min_z REAL, max_x REAL, max_y REAL, max_z REAL,
    stamp_ns INTEGER NOT NULL);
CREATE INDEX IF NOT EXISTS observations_by_label ON observations (label, seq);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS removals (
    id INTEGER NOT NULL, label TEXT NOT NULL, centroid TEXT NOT NULL, observations INTEGER NOT NULL,
    reason TEXT NOT NULL, removed_ns INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS object_changes (
    seq INTEGER PRIMARY KEY AUTOINCREMENT, object_id INTEGER NOT NULL, message BLOB NOT NULL);
"""
ADDED_COLUMNS = {  # table: [(column, declaration)], added to files written before them
    "instances": [
        ("views", "INTEGER NOT NULL DEFAULT 0"),
        ("looks", "INTEGER NOT NULL DEFAULT 0"),
        ("support", "REAL NOT NULL DEFAULT 1.0"),
        ("confirmed", "INTEGER NOT NULL DEFAULT 1"),
        ("missed", "INTEGER NOT NULL DEFAULT 0"),
        ("missed_since_ns", "INTEGER NOT NULL DEFAULT 0"),
        ("missing_since_ns", "INTEGER"),
    ],
    "observations": [
        ("cam_x", "REAL"),
        ("cam_y", "REAL"),
        ("cam_z", "REAL"),
        ("cut_by_frame", "INTEGER NOT NULL DEFAULT 0"),
    ],
}
INSTANCE_COLUMNS = (
    "id, label, centroid, aabb_min, aabb_max, score, observations, first_seen_ns, last_seen_ns,"
    " views, looks, support, confirmed, missed, missed_since_ns, missing_since_ns"
)
OBSERVATION_COLUMNS = (
    "label, score, x, y, z, min_x, min_y, min_z, max_x, max_y, max_z, stamp_ns, cam_x, cam_y, cam_z, cut_by_frame"
)


def _vector(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split(",")])


def _text(vector) -> str:
    return ",".join(repr(float(v)) for v in vector)


def _observation_row(o: Observation) -> tuple:
    camera = (None, None, None) if o.camera_world_m is None else tuple(float(v) for v in o.camera_world_m)
    point, low, high = o.point_world_m, o.aabb_min_world_m, o.aabb_max_world_m
    return (o.label, o.score, *point, *low, *high, o.stamp_ns, *camera, int(o.cut_by_frame))


class RegistryStore:
    def __init__(self, path: Path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")  # durable against a killed process
        self._db.executescript(SCHEMA)
        for table, columns in ADDED_COLUMNS.items():
            present = {row[1] for row in self._db.execute(f"PRAGMA table_info({table})")}
            for column, declaration in columns:
                if column not in present:
                    self._db.execute(f"ALTER TABLE {table} ADD COLUMN {column} {declaration}")

    @classmethod
    def open(cls, path: Path, registry: ObjectRegistry) -> tuple["RegistryStore", int, Path | None]:
        """The store at path with its registry loaded into `registry`: (store, instances loaded,
        where an unreadable file was moved aside or None). An unreadable file (not a database,
        truncated, rows that do not parse) is moved aside and an empty registry started
        (liftnav/state_files.py)."""

        def load(file: Path) -> tuple[RegistryStore, int]:
            store = cls(file)
            try:
                return store, store.load_into(registry)
            except BaseException:
                store.close()
                raise

        (store, count), moved = load_or_set_aside(Path(path), load, what="object registry")
        return store, count, moved

    def close(self) -> None:
        self._db.close()

    def save(self, registry: ObjectRegistry, changes: list[ObjectChange] = ()) -> None:
        """Writes the registry's objects and candidates, its unsaved observations (the whole history
        of a label that lost observations), its removals, the changes given and its counters in one
        transaction."""
        rewritten = sorted(registry.rewrite_labels)
        observations = [o for o in registry.unsaved if o.label not in registry.rewrite_labels]
        observations += [o for label in rewritten for o in registry.history(label)]
        with self._db:  # BEGIN ... COMMIT
            self._db.execute("BEGIN")
            self._db.executemany("DELETE FROM observations WHERE label = ?", [(label,) for label in rewritten])
            self._db.executemany(
                f"INSERT INTO observations ({OBSERVATION_COLUMNS}) VALUES ({', '.join('?' * 16)})",
                [_observation_row(o) for o in observations],
            )
            self._db.execute("DELETE FROM instances")
            self._db.executemany(
                f"INSERT INTO instances ({INSTANCE_COLUMNS}) VALUES ({', '.join('?' * 16)})",
                [
                    (
                        i.id,
                        i.label,
                        _text(i.centroid_world_m),
                        _text(i.aabb_min_world_m),
                        _text(i.aabb_max_world_m),
                        i.score,
                        i.observations,
                        i.first_seen_ns,
                        i.last_seen_ns,
                        i.views,
                        i.looks,
                        i.support,
                        int(i.confirmed),
                        i.missed,
                        i.missed_since_ns,
                        i.missing_since_ns,
                    )
                    for i in registry.clusters()
                ],
            )
            self._db.executemany(
                "INSERT INTO removals VALUES (?, ?, ?, ?, ?, ?)",
                [
                    (
                        r.instance.id,
                        r.instance.label,
                        _text(r.instance.centroid_world_m),
                        r.instance.observations,
                        r.reason,
                        r.removed_ns,
                    )
                    for r in registry.removals
                ],
            )
            self._db.executemany(
                "INSERT INTO object_changes (object_id, message) VALUES (?, ?)",
                [(c.object_id, c.encode()) for c in changes],
            )
            self._db.executemany(
                "INSERT OR REPLACE INTO meta VALUES (?, ?)",
                [
                    ("next_id", registry.next_id),
                    ("next_candidate_id", registry.next_candidate_id),
                    ("version", registry.version),
                ],
            )
        registry.unsaved.clear()
        registry.rewrite_labels.clear()
        registry.removals.clear()

    def removals(self) -> list[tuple[int, str, str, str]]:
        """The objects removed for lost support, oldest first: (id, label, centroid, reason)."""
        return self._db.execute("SELECT id, label, centroid, reason FROM removals ORDER BY rowid").fetchall()

    def changes(self) -> list[ObjectChange]:
        """Every object's changes, oldest first (the newest KEPT_PER_OBJECT of each); a row that does
        not decode (written by another version) is logged and skipped."""
        rows = self._db.execute(
            "SELECT message FROM (SELECT message, seq,"
            " ROW_NUMBER() OVER (PARTITION BY object_id ORDER BY seq DESC) AS newest FROM object_changes)"
            " WHERE newest <= ? ORDER BY seq",
            (KEPT_PER_OBJECT,),
        ).fetchall()
        changes = []
        for (message,) in rows:
            try:
                changes.append(ObjectChange.decode(message))
            except MessageError as exc:
                log.warning("a stored object change was skipped: %s", exc)
        return changes

    def load_into(self, registry: ObjectRegistry) -> int:
        """Restores the stored registry (the newest max_points_per_label observations of each label);
        returns how many instances it held."""
        count = _read_into(self._db, registry)
        keep = registry.params.max_points_per_label
        with self._db:  # what clustering no longer uses need not stay on disk
            self._db.execute("BEGIN")
            self._db.execute(
                "DELETE FROM observations WHERE seq IN (SELECT seq FROM ("
                " SELECT seq, ROW_NUMBER() OVER (PARTITION BY label ORDER BY seq DESC) AS newest"
                " FROM observations) WHERE newest > ?)",
                (keep,),
            )
            self._db.execute(
                "DELETE FROM object_changes WHERE seq IN (SELECT seq FROM ("
                " SELECT seq, ROW_NUMBER() OVER (PARTITION BY object_id ORDER BY seq DESC) AS newest"
                " FROM object_changes) WHERE newest > ?)",
                (KEPT_PER_OBJECT,),
            )
        return count

    @staticmethod
    def load_read_only(path: Path, registry: ObjectRegistry) -> int:
        """Restores the registry stored at path without writing anything (a read-only disk: the
        lifter serves what it had while it cannot write); returns how many instances it held."""
        for uri in (f"file:{path}?mode=ro", f"file:{path}?immutable=1"):  # the second: no -shm to read the WAL
            db = sqlite3.connect(uri, uri=True)
            try:
                return _read_into(db, registry)
            except sqlite3.Error:
                if "immutable" in uri:
                    raise
            finally:
                db.close()
        raise AssertionError("the loop returns or raises")


def _readable(db: sqlite3.Connection, table: str, columns: str) -> str:
    """The columns to select from a file that may predate some of them (read without the ALTER
    TABLE a writable file gets): a missing one reads as its declared default, or NULL."""
    present = {row[1] for row in db.execute(f"PRAGMA table_info({table})")}
    defaults = {column: declaration for column, declaration in ADDED_COLUMNS.get(table, [])}
    selected = []
    for column in (c.strip() for c in columns.split(",")):
        if column in present:
            selected.append(column)
        else:
            declaration = defaults.get(column, "")
            selected.append(declaration.split("DEFAULT", 1)[1].strip() if "DEFAULT" in declaration else "NULL")
    return ", ".join(selected)


def _read_into(db: sqlite3.Connection, registry: ObjectRegistry) -> int:
    """The stored registry put into `registry`; how many instances it held."""
    meta = dict(db.execute("SELECT key, value FROM meta"))
    instances = [
        Instance(
            id=row[0],
            label=row[1],
            centroid_world_m=_vector(row[2]),
            aabb_min_world_m=_vector(row[3]),
            aabb_max_world_m=_vector(row[4]),
            score=row[5],
            observations=row[6],
            first_seen_ns=row[7],
            last_seen_ns=row[8],
            views=row[9],
            looks=row[10],
            support=row[11],
            confirmed=bool(row[12]),
            missed=row[13],
            missed_since_ns=row[14],
            missing_since_ns=row[15],
        )
        for row in db.execute(f"SELECT {_readable(db, 'instances', INSTANCE_COLUMNS)} FROM instances ORDER BY id")
    ]
    keep = registry.params.max_points_per_label
    rows = db.execute(
        f"SELECT {_readable(db, 'observations', OBSERVATION_COLUMNS)} FROM ("
        " SELECT *, ROW_NUMBER() OVER (PARTITION BY label ORDER BY seq DESC) AS newest FROM observations)"
        " WHERE newest <= ? ORDER BY seq",
        (keep,),
    ).fetchall()
    observations = [
        Observation(
            r[0],
            r[1],
            np.array(r[2:5]),
            np.array(r[5:8]),
            np.array(r[8:11]),
            r[11],
            None if r[12] is None else np.array(r[12:15]),
            bool(r[15]),
        )
        for r in rows
    ]
    unplaced = sum(1 for o in observations if o.camera_world_m is None)
    if unplaced:
        log.info(
            "%d stored observations predate camera positions in the registry file: each counts as a view of its own",
            unplaced,
        )
    registry.restore(
        instances,
        observations,
        next_id=meta.get("next_id", 1),
        next_candidate_id=meta.get("next_candidate_id", -1),
        version=meta.get("version", 0),
    )
    return len(instances)
