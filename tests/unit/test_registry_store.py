import sqlite3

import numpy as np
import pytest

from services.lifter.lifting import Observation
from services.lifter.queries import ObjectQuery
from services.lifter.registry import ObjectRegistry, RegistryParams
from services.lifter.store import RegistryStore
from tests.unit.test_lifting import CLUSTERING_ONLY


def blob(centre, label, n=6, seed=0):
    rng = np.random.default_rng(seed)
    points = np.asarray(centre, float) + rng.normal(scale=0.03, size=(n, 3))
    return [
        Observation(label, 0.8, p, p - 0.2, p + 0.2, 10 + i, np.array([0.0, 0.0, 1.4]), cut_by_frame=i % 2 == 0)
        for i, p in enumerate(points)
    ]


def test_store_round_trip_keeps_instances_ids_and_history(tmp_path):
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    store = RegistryStore(tmp_path / "registry.sqlite")
    registry.add(blob([1, 1, 1], "tv") + blob([4, 1, 0.5], "couch"))
    store.save(registry)
    store.close()  # as if the process died: only what was committed is on disk

    restored = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    assert RegistryStore(tmp_path / "registry.sqlite").load_into(restored) == 2
    assert [(i.id, i.label, i.observations) for i in restored.instances()] == [
        (i.id, i.label, i.observations) for i in registry.instances()
    ]
    np.testing.assert_allclose(restored.instances()[0].centroid_world_m, registry.instances()[0].centroid_world_m)
    assert [o.cut_by_frame for o in restored.history("tv")] == [o.cut_by_frame for o in registry.history("tv")]
    # Clustering goes on from the stored history; ids stay; new objects get fresh ids.
    restored.add(blob([1, 1, 1], "tv", seed=1) + blob([8, 8, 1], "tv", seed=2))
    tv_ids = sorted(i.id for i in restored.instances() if i.label == "tv")
    assert tv_ids[0] == registry.instances()[0].id and tv_ids[1] == registry.next_id


def test_object_queries_filter_by_label_and_distance():
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    registry.add(blob([0, 0, 1], "chair") + blob([3, 0, 1], "chair", seed=1) + blob([0, 4, 1], "tv", seed=2))
    instances = registry.instances()
    assert {i.label for i in ObjectQuery(label="chair").select(instances)} == {"chair"}
    near = ObjectQuery(near_world_m=np.array([2.5, 0.0, 1.0]), radius_m=1.0).select(instances)
    assert [i.label for i in near] == ["chair"] and abs(near[0].centroid_world_m[0] - 3) < 0.2
    ordered = ObjectQuery(near_world_m=np.array([0.0, 3.5, 1.0])).select(instances)
    assert ordered[0].label == "tv"


@pytest.mark.parametrize(
    "params, message",
    [
        ({"near": "1,2"}, "three finite"),
        ({"radius_m": "2"}, "needs near"),
        ({"near": "1,2,3", "radius_m": "-1"}, "positive"),
    ],
)
def test_bad_object_queries_are_sentences(params, message):
    with pytest.raises(ValueError, match=message):
        ObjectQuery.parse(params.get)


@pytest.mark.parametrize("damage", ["not a database", "truncated", "a row that does not parse"])
def test_an_unreadable_registry_is_moved_aside_and_an_empty_one_started(tmp_path, damage, caplog):
    path = tmp_path / "registry.sqlite"
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    store = RegistryStore(path)
    registry.add(blob([1, 1, 1], "tv"))
    store.save(registry)
    store.close()
    if damage == "not a database":
        path.write_bytes(b"this is not a database" * 100)
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:1000])
    else:
        import sqlite3

        with sqlite3.connect(path) as db:
            db.execute("UPDATE instances SET centroid = 'north,east'")
    fresh = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    with caplog.at_level("ERROR"):
        reopened, count, moved = RegistryStore.open(path, fresh)
    assert count == 0 and fresh.instances() == [] and moved is not None
    assert moved.name.startswith("registry.sqlite.corrupt-") and moved.exists()
    assert str(path) in caplog.text and str(moved) in caplog.text and "could not be read" in caplog.text
    fresh.add(blob([2, 2, 1], "chair"))  # and it works as a store again
    reopened.save(fresh)
    reopened.close()
    again, count, moved_again = RegistryStore.open(path, ObjectRegistry(RegistryParams(**CLUSTERING_ONLY)))
    assert count == 1 and moved_again is None
    again.close()


def test_a_failing_registry_write_keeps_its_observations_for_the_next_one(tmp_path):
    import sqlite3

    path = tmp_path / "registry.sqlite"
    store = RegistryStore(path)
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    registry.add(blob([1, 1, 1], "tv"))
    store._db.execute("PRAGMA query_only = ON")  # read-only (root ignores file modes)
    with pytest.raises(sqlite3.OperationalError, match="readonly"):
        store.save(registry)
    assert registry.unsaved  # nothing lost: written with the next save
    store._db.execute("PRAGMA query_only = OFF")
    store.save(registry)
    store.close()
    restored = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    reopened, count, _ = RegistryStore.open(path, restored)
    assert count == 1 and restored.instances()[0].observations == registry.instances()[0].observations
    reopened.close()


def test_a_registry_file_from_before_cut_by_frame_is_read_on_a_read_only_disk(tmp_path):
    # A file the previous release wrote (no cut_by_frame column), read without the ALTER TABLE a
    # writable file gets: the missing column reads as its default.
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    store = RegistryStore(tmp_path / "registry.sqlite")
    registry.add(blob([1, 1, 1], "tv"))
    store.save(registry)
    store.close()
    db = sqlite3.connect(tmp_path / "registry.sqlite")
    db.execute("ALTER TABLE observations DROP COLUMN cut_by_frame")
    db.commit()
    db.close()

    restored = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    assert RegistryStore.load_read_only(tmp_path / "registry.sqlite", restored) == 1
    assert [o.cut_by_frame for o in restored.history("tv")] == [False] * 6
