"""Goal records kept by the navigator, newest last, bounded; persisted in SQLite when given a path,
so a restarted navigator still answers for the goals it had recorded. A goal the restart caught
before its end is recorded as failed (`navigator_restarted`): what kept it going is gone
(`interrupted` lists the ones whose robot may still fly them, to be braked). A store that cannot
be read is moved aside and an empty one started (liftnav/state_files.py)."""

import collections
import sqlite3
import threading
import time
import uuid
from collections.abc import Callable
from pathlib import Path

from liftnav.goal_record import ENDED, UNDER_WAY, GoalRecord, GoalState
from liftnav.state_files import WriteHealth, load_or_set_aside

SCHEMA = "CREATE TABLE IF NOT EXISTS goals (seq INTEGER PRIMARY KEY AUTOINCREMENT, goal_id TEXT UNIQUE, body TEXT)"


class GoalStoreError(Exception):
    """A goal could not be written to disk (read-only file, disk full); it is kept in memory."""


class GoalStore:
    """on_change(goal) is called after every save (the event stream's goal events)."""

    def __init__(
        self, max_goals: int = 1000, on_change: Callable[[GoalRecord], None] | None = None, path: Path | None = None
    ) -> None:
        self._goals: collections.OrderedDict[str, GoalRecord] = collections.OrderedDict()
        self._lock = threading.Lock()
        self._max_goals = max_goals
        self._on_change = on_change
        self._db = None
        self._path = None if path is None else Path(path)
        self.set_aside: Path | None = None  # where an unreadable goal store was moved at start
        self.interrupted: list[GoalRecord] = []  # goals under way when the last run ended, failed since
        self.writes = WriteHealth("goal records", self._path)
        if path is not None:
            (self._db, self._goals), self.set_aside = load_or_set_aside(Path(path), self._open, what="goal store")

    def _open(self, path: Path) -> tuple[sqlite3.Connection, collections.OrderedDict[str, GoalRecord]]:
        """The database and its newest goals; an unreadable one raises (sqlite3 or pydantic errors)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        db = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
        goals: collections.OrderedDict[str, GoalRecord] = collections.OrderedDict()
        try:
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")  # durable against a killed process
            db.execute(SCHEMA)
            rows = db.execute("SELECT body FROM goals ORDER BY seq DESC LIMIT ?", (self._max_goals,)).fetchall()
            for (body,) in reversed(rows):
                goal = GoalRecord.model_validate_json(body)
                if goal.status not in ENDED:
                    if goal.status in UNDER_WAY:
                        self.interrupted.append(goal)
                    goal = goal.changed(
                        status=GoalState.FAILED,
                        reason="navigator_restarted",
                        message=f"the navigator restarted while this goal was {goal.status}; send it again",
                    )
                goals[goal.goal_id] = goal
        except BaseException:
            db.close()
            raise
        return db, goals

    def create(self, robot_id: str, query: str | None) -> GoalRecord:
        goal = GoalRecord(
            goal_id=uuid.uuid4().hex[:12],
            robot_id=robot_id,
            status=GoalState.ACCEPTED,
            query=query,
            created_ns=time.time_ns(),
        )
        self.save(goal)
        return goal

    def save(self, goal: GoalRecord) -> None:
        with self._lock:
            self._goals[goal.goal_id] = goal
            evicted = []
            while len(self._goals) > self._max_goals:
                evicted.append(self._goals.popitem(last=False)[0])
            if self._db is not None:
                self._write(goal, evicted)
        if self._on_change is not None:
            self._on_change(goal)

    def _write(self, goal: GoalRecord, evicted: list[str]) -> None:
        """One transaction; a failure (read-only, disk full) is recorded and raised as GoalStoreError,
        the goal kept in memory, and the next save tries again."""
        try:
            with self._db:
                self._db.execute("BEGIN")
                self._db.execute(  # an update keeps the goal's place (seq)
                    "INSERT INTO goals (goal_id, body) VALUES (?, ?)"
                    " ON CONFLICT (goal_id) DO UPDATE SET body = excluded.body",
                    (goal.goal_id, goal.model_dump_json()),
                )
                self._db.executemany("DELETE FROM goals WHERE goal_id = ?", [(g,) for g in evicted])
        except sqlite3.Error as exc:
            self.writes.failed(exc)
            raise GoalStoreError(f"the navigator could not record the goal in {self._path} ({exc})") from None
        self.writes.succeeded()

    def get(self, goal_id: str) -> GoalRecord | None:
        with self._lock:
            return self._goals.get(goal_id)

    def for_robot(self, robot_id: str) -> list[GoalRecord]:
        with self._lock:
            return [g for g in self._goals.values() if g.robot_id == robot_id]

    def close(self) -> None:
        if self._db is not None:
            self._db.close()
