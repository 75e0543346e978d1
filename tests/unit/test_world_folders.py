"""World folders: a user's mesh (any format Open3D reads, any up axis) is a world; its camera
stations are placed on the mesh so that every room is seen."""

import json

import numpy as np
import pytest

from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.export import export_world
from liftnav_tools.sim.stations import survey
from liftnav_tools.sim.worlds import build_world
from tests.mesh_folder import FURNITURE, write_world_folder


def by_label(world) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {o.label: o.aabb() for o in world.furniture()}


def test_a_y_up_obj_folder_is_the_same_world_as_a_z_up_ply_one(tmp_path):
    known = write_world_folder(tmp_path / "z", up="z", suffix=".ply")
    z_up = build_world(str(tmp_path / "z"))
    write_world_folder(tmp_path / "y", up="y", suffix=".obj")
    y_up = build_world(str(tmp_path / "y"))  # world.json says "up_axis": "y"
    assert sorted(by_label(z_up)) == sorted(label for label, _, _ in FURNITURE)
    for obj in known:  # the boxes the folder was written with, in the z-up frame
        for world in (z_up, y_up):
            lo, hi = by_label(world)[obj["label"]]
            np.testing.assert_allclose(lo, obj["aabb_min"], atol=1e-5)
            np.testing.assert_allclose(hi, obj["aabb_max"], atol=1e-5)
    np.testing.assert_allclose(y_up.bounds_m(), z_up.bounds_m(), atol=1e-5)
    assert not any(o.label == "structure" for o in z_up.furniture())  # walls and floor are no goal
    assert z_up.camera_height_m == pytest.approx(1.4)  # 1.4 m above the floor the mesh has at z = 0


def test_generated_stations_see_both_rooms_where_one_orbit_at_the_centre_does_not(tmp_path):
    write_world_folder(tmp_path / "flat")
    world = build_world(str(tmp_path / "flat"))
    placed = survey(world)
    assert len(world.camera_stations) >= 2
    assert {x < 4.0 for x, _, _ in world.camera_stations} == {True, False}  # one each side of the partition
    assert placed.coverage >= 0.9
    centre = survey(world, stations=[(4.0, 3.3, 0.6)])  # World's old default: one orbit at the centre
    assert centre.coverage < placed.coverage
    vertices, triangles, _ = world.mesh_arrays()
    surface = SurfaceDistance(vertices.astype(float), triangles.astype(np.int64))
    for x, y, radius in world.camera_stations:  # every orbit keeps the camera 0.3 m off every surface
        assert 0.2 <= radius <= 0.6
        assert surface(np.array([[x, y, world.camera_height_m]]))[0] >= radius + 0.3 - 1e-6


def test_an_exported_world_is_a_world_folder_again(tmp_path):
    write_world_folder(tmp_path / "flat", up="y", suffix=".obj")
    world = build_world(str(tmp_path / "flat"))
    exported = export_world(world, tmp_path / "export", n_frames=4, show_progress=False)
    again = build_world(str(exported))  # mesh.ply + triangle_instances.npy + objects.json, z up
    boxes, boxes_again = by_label(world), by_label(again)
    assert sorted(boxes_again) == sorted(boxes)
    for label, box in boxes.items():
        np.testing.assert_allclose(boxes_again[label], box, atol=1e-4)
    assert len(np.load(exported / "triangle_instances.npy")) == len(world.mesh_arrays()[1])


def test_bad_world_folders_are_refused_with_a_sentence(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="has no mesh: put the mesh in it as mesh.ply"):
        build_world(str(empty))
    folder = tmp_path / "flat"
    objects = write_world_folder(folder)
    misplaced = objects + [{"id": 7, "label": "tv", "aabb_min": [20, 20, 1], "aabb_max": [21, 21, 2]}]
    (folder / "objects.json").write_text(json.dumps(misplaced))
    with pytest.raises(ValueError, match=r"object 7 \(tv\); are the boxes in the mesh's frame"):
        build_world(str(folder))
    (folder / "objects.json").write_text(json.dumps([{"id": 1, "label": "tv"}]))
    with pytest.raises(ValueError, match="entry 0 needs id, label, aabb_min"):
        build_world(str(folder))
    (folder / "objects.json").write_text(json.dumps(objects))
    np.save(folder / "triangle_instances.npy", np.ones(5, np.int32))
    with pytest.raises(ValueError, match="has 5 ids for the"):
        build_world(str(folder))
    with pytest.raises(ValueError, match="is for a world folder"):
        build_world("demo", up_axis="y")
    with pytest.raises(ValueError, match="or a folder holding mesh.ply"):
        build_world(str(tmp_path / "nowhere"))


def test_a_built_in_name_wins_over_a_folder_of_that_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demo").mkdir()
    assert build_world("demo").size_m == (6.0, 5.0, 2.7)  # the built-in demo world
    with pytest.raises(ValueError, match="has no mesh"):
        build_world("./demo")  # the folder, named as a path
