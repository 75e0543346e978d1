"""Goal records kept by the gateway, newest last, bounded."""

import collections
import threading
import time
import uuid
from collections.abc import Callable

from services.gateway.schemas import GoalOut


class GoalStore:
    """on_change(goal) is called after every save (the event stream's goal events)."""

    def __init__(self, max_goals: int = 1000, on_change: Callable[[GoalOut], None] | None = None) -> None:
        self._goals: collections.OrderedDict[str, GoalOut] = collections.OrderedDict()
        self._lock = threading.Lock()
        self._max_goals = max_goals
        self._on_change = on_change

    def create(self, robot_id: str, query: str | None) -> GoalOut:
        goal = GoalOut(
            goal_id=uuid.uuid4().hex[:12], robot_id=robot_id, status="accepted", query=query, created_ns=time.time_ns()
        )
        self.save(goal)
        return goal

    def save(self, goal: GoalOut) -> None:
        with self._lock:
            self._goals[goal.goal_id] = goal
            while len(self._goals) > self._max_goals:
                self._goals.popitem(last=False)
        if self._on_change is not None:
            self._on_change(goal)

    def get(self, goal_id: str) -> GoalOut | None:
        with self._lock:
            return self._goals.get(goal_id)

    def for_robot(self, robot_id: str) -> list[GoalOut]:
        with self._lock:
            return [g for g in self._goals.values() if g.robot_id == robot_id]
