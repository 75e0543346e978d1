"""`liftnav up`'s state folders: a key per source, a folder per robot and source, an older
LiftNav's state set aside whole, and the sentence that says what is resumed."""

import os

from liftnav_tools.sim.worlds import build_world
from liftnav_tools.state_layout import describe, recording_key, set_aside_legacy, state_layout, world_key


def test_sources_are_told_apart_by_what_they_are(tmp_path):
    one, two = tmp_path / "a" / "office", tmp_path / "b" / "office"
    for folder in (one, two):
        folder.mkdir(parents=True)
        (folder / "depth.png").write_bytes(b"x" * 100)
    assert recording_key(one) == recording_key(one) and recording_key(one).startswith("dataset-office-")
    assert recording_key(one) != recording_key(two)  # two recordings of one size and name, elsewhere
    bag = tmp_path / "run.mcap"
    bag.write_bytes(b"y" * 10)
    before = recording_key(bag)
    os.utime(bag, ns=(1, 1))
    assert before != recording_key(bag) and before.startswith("bag-run-")  # rewritten in place: a new one
    assert world_key(build_world("demo")) != world_key(build_world("kitchen"))
    assert world_key(build_world("demo")) == world_key(build_world("demo"))


def test_a_robot_has_a_folder_per_source_and_a_fleet_a_folder_of_its_own(tmp_path):
    alone = state_layout(tmp_path, {"robot1": "world-demo-1"})
    assert alone.by_robot == {"robot1": tmp_path / "robot1" / "world-demo-1"}
    assert alone.shared == alone.by_robot["robot1"]  # one robot's shared records are its own
    fleet = state_layout(tmp_path, {"robot1": "world-demo-1", "robot2": "world-hall-2"})
    assert fleet.by_robot["robot1"] == alone.by_robot["robot1"] and fleet.shared.name.startswith("fleet-")
    assert state_layout(tmp_path, {"robot1": "world-demo-1", "robot2": "world-kitchen-3"}).shared != fleet.shared


def test_an_older_layout_is_moved_aside_whole_and_nothing_else(tmp_path):
    (tmp_path / "mapper-robot1" / "snapshot-1").mkdir(parents=True)
    (tmp_path / "registry-robot1.sqlite").write_bytes(b"db")
    (tmp_path / "goals.sqlite").write_bytes(b"db")
    (tmp_path / "robot1" / "world-demo-1").mkdir(parents=True)  # the new layout stays
    moved = set_aside_legacy(tmp_path)
    assert moved is not None and moved.name.startswith("set-aside-")
    assert sorted(p.name for p in moved.iterdir()) == ["goals.sqlite", "mapper-robot1", "registry-robot1.sqlite"]
    assert (moved / "mapper-robot1" / "snapshot-1").is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([moved.name, "robot1"])
    assert set_aside_legacy(tmp_path) is None


def test_the_sentence_says_what_is_resumed_or_that_it_starts_fresh(tmp_path):
    folder = tmp_path / "robot1" / "world-demo-1"
    fresh = describe(folder, "the world demo")
    assert fresh == f"starting fresh for the world demo in {folder} (nothing saved for it yet)"
    (folder / "mapper-robot1" / "snapshot-3").mkdir(parents=True)
    (folder / "registry-robot1.sqlite").write_bytes(b"db")
    sentence = describe(folder, "the world demo")
    assert sentence.startswith("resuming its map (saved ")
    assert sentence.endswith(f"its objects for the world demo from {folder}")


def test_real_recordings_get_keys_of_their_own_kind():
    """Recordings nobody here made (shared/data/real): a 7-Scenes folder and a RealSense SDK bag."""
    import pytest

    from tests.conftest import REAL_DATA

    folder = REAL_DATA / "7scenes_redkitchen_seq01_500f"
    bag = REAL_DATA / "realsense_d435_rosbag1" / "single_depth_color_640x480.bag"
    if not (folder.is_dir() and bag.is_file()):
        pytest.skip(f"the real recordings are not in {REAL_DATA}")
    assert recording_key(folder).startswith("dataset-7scenes_redkitchen_seq01_500f-")
    assert recording_key(bag).startswith("bag-single_depth_color_640x480-")
    assert recording_key(folder) == recording_key(folder)  # nothing in it changed
