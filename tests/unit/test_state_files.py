"""Unreadable state files are moved aside; a locked or unopenable database is not (liftnav/state_files.py)."""

import sqlite3

import pytest

from liftnav.state_files import load_or_set_aside


def test_a_locked_database_is_left_where_it_is_and_its_error_stands(tmp_path):
    path = tmp_path / "registry.sqlite"
    path.write_bytes(b"held by another process")

    def locked(_path):
        raise sqlite3.OperationalError("database is locked")

    with pytest.raises(sqlite3.OperationalError, match="locked"):
        load_or_set_aside(path, locked, what="object registry")
    assert path.read_bytes() == b"held by another process" and list(tmp_path.iterdir()) == [path]


def test_a_damaged_file_is_moved_aside_with_its_companions_and_loaded_fresh(tmp_path):
    path = tmp_path / "goals.sqlite"
    path.write_bytes(b"garbage")
    (tmp_path / "goals.sqlite-wal").write_bytes(b"wal")
    calls = []

    def load(file):
        calls.append(file)
        if file.exists():
            raise sqlite3.DatabaseError("file is not a database")
        return "fresh"

    result, moved = load_or_set_aside(path, load, what="goal store")
    assert result == "fresh" and len(calls) == 2 and moved.read_bytes() == b"garbage"
    assert moved.with_name(moved.name + "-wal").read_bytes() == b"wal" and not path.exists()


def test_write_health_reports_a_failure_until_a_write_works_again(tmp_path, caplog):
    from liftnav.state_files import WriteHealth

    writes = WriteHealth("goal records", tmp_path / "goals.sqlite")
    with caplog.at_level("INFO"):
        writes.failed(OSError(28, "No space left on device"))
        writes.failed(OSError(28, "No space left on device"))
        assert writes.failures == 2 and "No space left" in writes.error
        assert caplog.text.count("could not write the goal records") == 1  # when writing stops, not per retry
        writes.succeeded()
    assert writes.error is None and writes.failures == 2 and "written to" in caplog.text
