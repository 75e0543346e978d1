"""The lifter on a disk that cannot take its registry: it starts, serves what the file held,
says so, and writes again once it can. A real read-only tmpfs, and a full one."""

import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import ZenohSettings, open_session
from services.lifter.lifting import Observation
from services.lifter.registry_params import RegistryParams
from services.lifter.service import LifterService
from services.lifter.settings import LifterSettings
from services.lifter.store import RegistryStore
from tests.unit.test_lifting import CLUSTERING_ONLY


def blob(centre, label, n=6):
    rng = np.random.default_rng(0)
    points = np.asarray(centre, float) + rng.normal(scale=0.03, size=(n, 3))
    return [Observation(label, 0.8, p, p - 0.2, p + 0.2, i, np.zeros(3)) for i, p in enumerate(points)]


@pytest.fixture
def session():
    session = open_session(ZenohSettings())  # a real session of its own: the registry is published on it
    try:
        yield session
    finally:
        session.close()


def lifter(path, session) -> LifterService:
    settings = LifterSettings(registry_path=path, registry=RegistryParams(**CLUSTERING_ONLY))
    service = LifterService(settings, session)
    service._objects_pub = session.declare_publisher(keys.objects(settings.robot_id))  # as run() declares them
    service._changes_pub = session.declare_publisher(keys.object_changes(settings.robot_id))
    return service


def test_a_read_only_registry_is_read_served_and_written_once_writable(small_disk, session, caplog):
    path = small_disk.path / "registry.sqlite"
    first = lifter(path, session)
    first.registry.add(blob([1, 1, 1], "tv"))
    first._publish_registry()
    first.store.close()  # as a lifter that stopped
    small_disk.read_only(True)
    caplog.set_level("INFO")
    second = lifter(path, session)
    assert [(i.id, i.label) for i in second.registry.instances()] == [(1, "tv")]  # what the file held
    assert second.store is None and "unable to open" in second.status()["registry_write_error"]
    assert f"could not write the object registry to {path}" in caplog.text
    assert "cannot be written yet" in caplog.text
    second.registry.add(blob([4, 1, 0.5], "couch"))
    second._publish_registry()  # still read-only: counted, nothing lost
    assert second.status()["registry_write_failures"] == 2 and second.registry.unsaved
    small_disk.read_only(False)
    second.registry.add(blob([4, 1, 0.5], "couch"))
    second._publish_registry()
    assert second.status()["registry_write_error"] is None and not second.registry.unsaved
    assert "is written to" in caplog.text
    second.store.close()
    restored = lifter(path, session)
    assert sorted(i.label for i in restored.registry.instances()) == ["couch", "tv"]
    restored.store.close()


def test_a_full_disk_keeps_the_registry_in_memory_until_it_has_room(small_disk, session):
    path = small_disk.path / "registry.sqlite"
    service = lifter(path, session)
    service.registry.add(blob([1, 1, 1], "tv"))
    service._publish_registry()
    small_disk.fill()
    for i in range(40):  # enough rows that SQLite needs new pages
        service.registry.add(blob([1 + i, 5, 1], "chair"))
        service._publish_registry()
    assert "full" in service.status()["registry_write_error"]
    (small_disk.path / "filler").unlink()
    service.registry.add(blob([1, 9, 1], "chair"))
    service._publish_registry()
    assert service.status()["registry_write_error"] is None
    service.store.close()
    reread = RegistryStore.load_read_only(path, service.registry.__class__(service.registry.params))
    assert reread == len(service.registry.clusters())
