"""Goal records on disk: what a restarted navigator reads back."""

from liftnav.goal_record import GoalState
from services.navigator.goal_store import GoalStore


def test_goals_survive_a_restart_in_order_and_an_interrupted_one_is_failed(tmp_path):
    path = tmp_path / "goals.sqlite"
    store = GoalStore(path=path)
    done = store.create("robot1", "go to the tv")
    store.save(done.changed(status=GoalState.PLANNING))
    store.save(store.get(done.goal_id).changed(status=GoalState.FAILED, reason="goal_blocked", planner="fast"))
    interrupted = store.create("robot1", "go to the bed")
    store.save(interrupted.changed(status=GoalState.PLANNING))
    other = store.create("robot2", None)
    store.close()  # as good as killed: every save is a committed transaction

    reopened = GoalStore(path=path)
    assert [g.goal_id for g in reopened.for_robot("robot1")] == [done.goal_id, interrupted.goal_id]
    assert reopened.get(done.goal_id).reason == "goal_blocked" and reopened.get(done.goal_id).planner == "fast"
    after = reopened.get(interrupted.goal_id)
    assert (after.status, after.reason) == ("failed", "navigator_restarted") and "send it again" in after.message
    assert reopened.get(other.goal_id).robot_id == "robot2"
    reopened.close()


def test_the_bound_holds_on_disk_too(tmp_path):
    path = tmp_path / "goals.sqlite"
    store = GoalStore(max_goals=3, path=path)
    goals = [store.create("robot1", f"goal {i}") for i in range(5)]
    store.close()
    reopened = GoalStore(max_goals=10, path=path)
    assert [g.goal_id for g in reopened.for_robot("robot1")] == [g.goal_id for g in goals[2:]]
    reopened.close()


def test_an_unreadable_goal_store_is_moved_aside_and_an_empty_one_started(tmp_path, caplog):
    import sqlite3

    path = tmp_path / "goals.sqlite"
    store = GoalStore(path=path)
    store.create("robot1", "go to the tv")
    store.close()
    with sqlite3.connect(path) as db:
        db.execute('UPDATE goals SET body = \'{"not": "a goal"}\'')
    with caplog.at_level("ERROR"):
        reopened = GoalStore(path=path)
    assert reopened.for_robot("robot1") == [] and reopened.set_aside is not None
    assert reopened.set_aside.name.startswith("goals.sqlite.corrupt-") and str(path) in caplog.text
    kept = reopened.create("robot1", "go to the couch")
    reopened.close()
    assert [g.goal_id for g in GoalStore(path=path).for_robot("robot1")] == [kept.goal_id]

    path.write_bytes(b"\x00" * 4096)  # not a database at all
    assert GoalStore(path=path).set_aside is not None


def test_a_goal_store_that_cannot_write_keeps_goals_in_memory_says_so_and_recovers(tmp_path):
    import pytest

    from services.navigator.goal_store import GoalStoreError

    store = GoalStore(path=tmp_path / "goals.sqlite")
    store._db.execute("PRAGMA query_only = ON")  # as a read-only file (root ignores file modes)
    with pytest.raises(GoalStoreError, match="could not record the goal"):
        store.create("robot1", "go to the tv")
    assert "readonly" in store.writes.error and store.writes.failures == 1
    assert len(store.for_robot("robot1")) == 1  # kept in memory
    store._db.execute("PRAGMA query_only = OFF")  # writable again: the next save goes through
    store.create("robot1", "go to the couch")
    assert store.writes.error is None

    pages = store._db.execute("PRAGMA page_count").fetchone()[0]
    store._db.execute(f"PRAGMA max_page_count = {pages}")  # the disk is full
    with pytest.raises(GoalStoreError, match="full"):
        for n in range(2000):
            store.create("robot1", f"go to the chair #{n} " + "x" * 150)
    assert "full" in store.writes.error
    store._db.execute("PRAGMA max_page_count = 1000000")
    store.create("robot1", "go to the bed")
    assert store.writes.error is None
    store.close()
