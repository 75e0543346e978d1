import json

import numpy as np
import pytest

from liftnav.geometry import look_at
from liftnav.images import decode_rgb, decode_uint16_png
from liftnav_tools.datasets import open_dataset
from liftnav_tools.sim.export import REPLICA_DEPTH_SCALE_PER_M, export_world
from liftnav_tools.sim.render import Renderer, default_intrinsics
from liftnav_tools.sim.worlds import build_world


def test_demo_world_has_the_objects_of_a_living_room(demo_world):
    labels = [o.label for o in demo_world.furniture()]
    for label in ("tv", "couch", "dining table", "potted plant"):
        assert label in labels
    assert labels.count("chair") == 2
    assert demo_world.size_m == (6.0, 5.0, 2.7)
    vertices, triangles, instance = demo_world.mesh_arrays()
    assert len(instance) == len(triangles) and set(np.unique(instance)) == {o.id for o in demo_world.objects}


def test_rendered_depth_is_the_analytic_distance_to_a_wall(demo_world):
    # Standing at x = 1 looking at the wall x = 0 (no furniture in between at this height).
    renderer = Renderer(demo_world)
    intrinsics = default_intrinsics(64, 48)
    frame = renderer.render(look_at([1.0, 2.0, 2.2], [0.0, 2.0, 2.2]), intrinsics)
    assert frame.depth_m[24, 32] == pytest.approx(1.0, abs=1e-4)
    wall_ids = {o.id for o in demo_world.objects if o.label == "wall"}
    assert frame.instance[24, 32] in wall_ids
    # Off-axis pixels: z-depth, not ray length, stays 1.0 on a plane facing the camera.
    assert frame.depth_m[24, 5] == pytest.approx(1.0, abs=1e-4)


def test_unknown_world_names_the_built_in_ones():
    with pytest.raises(ValueError, match="demo"):
        build_world("nope")


def test_export_writes_the_replica_layout_and_the_reader_reads_it_back(tmp_path, demo_world):
    out = export_world(demo_world, tmp_path / "demo", n_frames=6, width_px=64, height_px=48, show_progress=False)
    for name in (
        "traj.txt",
        "cam_params.json",
        "mesh.ply",
        "objects.json",
        "results/frame000005.jpg",
        "results/depth000005.png",
        "results/instance000005.png",
    ):
        assert (out / name).is_file(), name
    objects = json.loads((out / "objects.json").read_text())
    tv = next(o for o in objects if o["label"] == "tv")
    assert set(tv) == {"id", "label", "aabb_min", "aabb_max", "centroid"}
    np.testing.assert_allclose(tv["centroid"], (np.array(tv["aabb_min"]) + tv["aabb_max"]) / 2)

    dataset = open_dataset(out)
    assert len(dataset) == 6
    frame = dataset[5]
    assert frame.intrinsics.width_px == 64 and frame.depth_scale_per_m == REPLICA_DEPTH_SCALE_PER_M
    assert decode_rgb(frame.color).shape == (48, 64, 3)
    depth = decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m
    assert 0.3 < depth[24, 32] < 7.0
    assert frame.instance_labels[tv["id"]] == "tv"
    rendered = Renderer(demo_world).render(frame.world_from_camera, frame.intrinsics)
    np.testing.assert_allclose(depth, rendered.depth_m, atol=1.0 / REPLICA_DEPTH_SCALE_PER_M)


def test_export_renders_640_by_480(tmp_path, demo_world):
    out = export_world(demo_world, tmp_path / "vga", n_frames=2, width_px=640, height_px=480, show_progress=False)
    assert decode_uint16_png((out / "results/depth000001.png").read_bytes()).shape == (480, 640)


def test_camera_path_sees_every_object(demo_dataset, demo_world):
    seen = set()
    for frame in open_dataset(demo_dataset):
        seen |= set(np.unique(decode_uint16_png(frame.instance_png)).tolist())
    assert {o.id for o in demo_world.furniture()} <= seen


def test_not_a_dataset(tmp_path):
    with pytest.raises(ValueError, match="Replica layout"):
        open_dataset(tmp_path)
