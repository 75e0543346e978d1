"""Map versions never go back across restarts, however abrupt (services/mapper/versions.py)."""

from services.mapper.versions import BLOCK, MapVersions


def test_versions_after_a_restart_are_above_every_version_handed_out_before(tmp_path):
    first = MapVersions(tmp_path, resumed=0)
    published = [first.next() for _ in range(1500)]  # then killed: nothing closed, nothing flushed
    assert published == list(range(1, 1501))
    restarted = MapVersions(tmp_path, resumed=700)  # its newest snapshot was taken at version 700
    assert restarted.current >= max(published) and restarted.next() > max(published)
    assert int((tmp_path / "VERSIONS").read_text()) <= restarted.current + BLOCK + 1


def test_without_a_folder_or_with_a_garbled_reservation_versions_go_on_from_the_snapshot(tmp_path, caplog):
    assert MapVersions(None, resumed=42).next() == 43
    (tmp_path / "VERSIONS").write_text("not a number")
    with caplog.at_level("ERROR"):
        versions = MapVersions(tmp_path, resumed=42)
    assert versions.next() == 43 and "could not be read" in caplog.text and str(tmp_path) in caplog.text
    assert int((tmp_path / "VERSIONS").read_text()) > 43  # a fresh reservation replaced it
