"""Edits of a simulated robot's world (liftnav_tools/sim/world_edits.py): a box added, an object moved,
a script read; bad edits refused with what is wrong."""

import json

import numpy as np
import pytest

from liftnav_tools.sim.world_edits import apply_edit, load_script, parse_edit
from liftnav_tools.sim.worlds import build_world


def test_a_box_added_is_structure_with_a_new_id_and_the_world_before_is_unchanged():
    world = build_world("demo")
    edit = parse_edit('{"add_box": {"center_world_m": [2.0, 2.5, 1.4], "size_m": [0.4, 0.4, 0.4]}}')
    edited, new_id = apply_edit(world, edit)
    added = next(o for o in edited.objects if o.id == new_id)
    assert added.is_structure and added.label == "box" and new_id not in world.labels()
    lo, hi = added.aabb()
    np.testing.assert_allclose(lo, [1.8, 2.3, 1.2]) and np.testing.assert_allclose(hi, [2.2, 2.7, 1.6])


def test_an_object_moved_keeps_its_id_and_label():
    world = build_world("demo")
    edited, moved_id = apply_edit(world, parse_edit('{"move_object": {"label": "tv", "by_m": [-1.0, 0.0, 0.0]}}'))
    before = next(o for o in world.objects if o.id == moved_id)
    after = next(o for o in edited.objects if o.id == moved_id)
    assert after.label == "tv"
    np.testing.assert_allclose(after.aabb()[0], before.aabb()[0] + [-1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("payload", "sentence"),
    [
        ('{"add_box": {"center_world_m": [1, 2], "size_m": [1, 1, 1]}}', "add_box"),
        ('{"move_object": {"by_m": [1, 0, 0]}}', "name the object by id or by label"),
        ('{"add_box": {"center_world_m": [1, 2, 3], "size_m": [1, 1, 1]}, "move_object": {"id": 3, "by_m": [0, 0, 1]}}',
         "an edit is add_box, move_object or remove_object"),
        ("not json", "not a world edit"),
    ],
)  # fmt: skip
def test_bad_edits_say_what_is_wrong(payload, sentence):
    with pytest.raises(ValueError, match=sentence):
        parse_edit(payload)


def test_a_removed_object_leaves_the_world_and_its_instance_images():
    world = build_world("demo")
    edited, removed_id = apply_edit(world, parse_edit('{"remove_object": {"label": "tv"}}'))
    assert removed_id in world.labels() and removed_id not in edited.labels()
    assert removed_id not in set(edited.mesh_arrays()[2].tolist())


def test_moving_an_object_the_world_lacks_names_what_it_holds():
    with pytest.raises(ValueError, match="the world demo has no object 'toilet' to move; it holds bench, chair"):
        apply_edit(build_world("demo"), parse_edit('{"move_object": {"label": "toilet", "by_m": [1, 0, 0]}}'))


def test_a_script_is_read_in_time_order_and_a_bad_entry_names_its_place(tmp_path):
    script = tmp_path / "edits.json"
    script.write_text(json.dumps([
        {"at_s": 5.0, "move_object": {"id": 12, "by_m": [0, 1, 0]}},
        {"at_s": 1.5, "add_box": {"center_world_m": [1, 1, 1], "size_m": [0.5, 0.5, 0.5]}},
    ]))  # fmt: skip
    assert [edit.at_s for edit in load_script(script)] == [1.5, 5.0]
    script.write_text(json.dumps([{"at_s": -1, "add_box": {"center_world_m": [1, 1, 1], "size_m": [1, 1, 1]}}]))
    with pytest.raises(ValueError, match="edits.json, edit 0: not a world edit"):
        load_script(script)
