"""The TSDF and the planning grid on a plane: analytic ground truth (nvblox-style primitive tests)."""

import logging

import numpy as np
import pytest

from liftnav.messages import MapSlices
from services.mapper.free_space import free_cells
from services.mapper.mapping import Mapper
from services.mapper.occupancy import PlanningGrid
from services.mapper.snapshot import load_snapshot, save_snapshot
from services.mapper.tsdf import TsdfMap, TsdfParams

W, H = 160, 120
CAMERA = np.array([[100.0, 0, 79.5], [0, 100.0, 59.5], [0, 0, 1]])
PLANE_Z_M = 2.0  # the camera at the origin looks along +z (identity pose) at a plane z = 2
SCALE = 1000.0  # depth units per metre
GREY = np.full((H, W, 3), 128, np.uint8)


def plane_depth():
    return np.full((H, W), PLANE_Z_M * SCALE, np.uint16)


def plane_mapper(**kwargs) -> Mapper:
    return Mapper(
        TsdfParams(block_count=2000),
        planning_cell_m=0.05,
        bounds_min_m=(-2, -2, -0.4),
        bounds_max_m=(2, 2, 3),
        **kwargs,
    )


def test_tsdf_of_a_plane_has_its_zero_crossing_at_the_plane():
    tsdf = TsdfMap(TsdfParams(block_count=2000))
    for _ in range(3):
        blocks = tsdf.integrate(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    keys, sdf_m, weight = tsdf.block_voxels(blocks)
    r = tsdf.params.block_resolution
    local = np.indices((r, r, r)).transpose(1, 2, 3, 0)[..., ::-1]  # [z, y, x] -> (x, y, z) per voxel
    z_m = ((keys[:, None, None, None, :] * r + local) * tsdf.params.voxel_size_m)[..., 2]
    observed = weight > 0
    expected = PLANE_Z_M - z_m  # signed distance along the viewing ray, positive in front
    near = observed & (np.abs(expected) < 0.07)  # inside the truncation band (4 voxels, 8 cm)
    assert near.sum() > 500
    np.testing.assert_allclose(sdf_m[near], expected[near], atol=0.011)


def test_a_colour_map_refuses_a_frame_without_colour():
    with pytest.raises(ValueError, match="colour"):
        TsdfMap(TsdfParams(block_count=1000)).integrate(plane_depth(), SCALE, CAMERA, np.eye(4))
    depth_only = TsdfMap(TsdfParams(block_count=1000, integrate_color=False))
    assert len(depth_only.integrate(plane_depth(), SCALE, CAMERA, np.eye(4))) > 0


def test_raycast_fused_depth_matches_the_plane():
    tsdf = TsdfMap(TsdfParams(block_count=2000))
    blocks = tsdf.integrate(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    depth = tsdf.raycast_depth(blocks, CAMERA, np.eye(4), W, H)
    valid = depth > 0
    assert valid.mean() > 0.95
    np.testing.assert_allclose(np.median(depth[valid]), PLANE_Z_M, atol=0.01)


def test_the_fused_colour_comes_back_from_its_view():
    tsdf = TsdfMap(TsdfParams(block_count=2000))
    colour = np.zeros((H, W, 3), np.uint8)
    colour[:, : W // 2] = (200, 40, 10)  # two halves: a colour scale or channel swap would show
    colour[:, W // 2 :] = (10, 90, 220)
    for _ in range(3):
        tsdf.integrate(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=colour)
    rendered = tsdf.raycast_color(CAMERA, np.eye(4), W, H)
    assert rendered.dtype == np.uint8 and rendered.shape == (H, W, 3)
    inner = (slice(10, H - 10), np.r_[10 : W // 2 - 10, W // 2 + 10 : W - 10])
    assert np.abs(rendered[inner].astype(int) - colour[inner].astype(int)).max() <= 3
    with pytest.raises(ValueError, match="does not fuse colour"):
        TsdfMap(TsdfParams(block_count=1000, integrate_color=False)).raycast_color(CAMERA, np.eye(4), W, H)


def test_free_cells_stop_short_of_the_surface():
    depth_m = plane_depth() / np.float32(SCALE)
    origin, shape = np.array([-2.0, -2.0, -0.4]), (80, 80, 68)
    flat = free_cells(
        depth_m,
        CAMERA,
        np.eye(4),
        origin_m=origin,
        shape=shape,
        cell_size_m=0.05,
        stride_px=8,
        step_m=0.05,
        stop_short_m=0.1,
    )
    z_m = origin[2] + (np.unravel_index(flat, shape)[2] + 0.5) * 0.05
    assert z_m.max() < PLANE_Z_M - 0.05
    assert z_m.min() < 0.05  # from the camera on
    x_cells = np.unravel_index(flat, shape)[0]
    assert x_cells.min() > 0 and x_cells.max() < shape[0] - 1  # within the frustum, not the whole grid


def cells_at(grid, points):
    cells, inside = grid.cell_index(np.asarray(points, float))
    assert inside.all()
    return [tuple(c) for c in cells]


def test_planning_grid_marks_the_plane_occupied_the_space_before_it_free_and_measures_distance():
    mapper = plane_mapper()
    for _ in range(2):
        mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    mapper.carve(plane_depth(), SCALE, CAMERA, np.eye(4))
    assert mapper.update_grid()
    grid = mapper.grid
    plane, before, behind = cells_at(grid, [[0.0, 0.0, 2.01], [0.0, 0.0, 1.0], [0.0, 0.0, 2.5]])
    assert grid.states[plane] == MapSlices.OCCUPIED
    assert grid.states[before] == MapSlices.FREE
    assert grid.states[behind] == MapSlices.UNKNOWN  # never seen: beyond the truncation band
    # 1 m in front of the plane, but the unknown space beside the frustum is an obstacle too.
    assert 0.0 < grid.distance_m[before] <= 1.0
    assert grid.distance_m[plane] == 0.0
    assert not mapper.update_grid()  # nothing new fused


def test_a_phantom_at_the_edge_of_the_view_is_unfused_wherever_integration_wrote_it():
    """A body 1.2 m away at the image's right edge (rays 35-39 degrees off the optical axis), fused
    in front of the plane, then unfused at its pixels (Mapper.clear_phantom): no cell it made
    occupied stays so, its outline's included, and the plane beside it stays. (A band traced along
    each pixel's ray, as it was, left a fifth of the band at that angle and voxels at the outline.)"""
    mapper = plane_mapper()
    depth = plane_depth()
    body = np.zeros(depth.shape, bool)
    body[40:80, 150:160] = True
    depth[body] = 1.2 * SCALE
    mapper.integrate_frame(depth, SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    assert mapper.update_grid()
    v, u = np.nonzero(body)
    rays = np.column_stack([(u - CAMERA[0, 2]) / CAMERA[0, 0], (v - CAMERA[1, 2]) / CAMERA[1, 1], np.ones_like(u)])
    near_body = np.zeros(mapper.grid.shape, bool)
    for z_m in np.linspace(1.0, 1.4, 41):  # the cells about the body's pixels, in front and behind
        cells, inside = mapper.grid.cell_index(rays * z_m)
        near_body[tuple(cells[inside].T)] = True
    assert (mapper.grid.tsdf_occupied & near_body).sum() > 20
    assert mapper.clear_phantom(np.where(body, depth, 0), SCALE, CAMERA, np.eye(4)) > 0
    mapper.update_grid()
    assert not (mapper.grid.tsdf_occupied & near_body).any()
    plane, beside = cells_at(mapper.grid, [[0.0, 0.0, 2.01], [0.55, 0.0, 2.01]])
    assert mapper.grid.tsdf_occupied[plane] and mapper.grid.tsdf_occupied[beside]


def test_fused_blocks_fold_into_the_cells_they_cover_voxel_by_voxel():
    """The compiled fold against the definition, voxel by voxel: a cell is occupied when an observed
    voxel in it has sdf <= 0, free when one has sdf > 0; a block partly outside the grid is counted."""
    grid = PlanningGrid(
        bounds_min_m=(0, 0, 0), bounds_max_m=(0.6, 0.4, 0.4), cell_size_m=0.05, tsdf_voxel_m=0.02, block_resolution=10
    )
    rng = np.random.default_rng(5)
    keys = np.array([[0, 0, 0], [1, 1, 0], [2, 0, 1], [2, 1, 1], [3, 0, 0]])  # the last lies outside
    sdf = rng.uniform(-0.05, 0.05, (len(keys), 10, 10, 10)).astype(np.float32)
    weight = (rng.random(sdf.shape) > 0.7).astype(np.float32)
    grid.update_blocks(keys, sdf, weight)
    occupied, free = np.zeros(grid.shape, bool), np.zeros(grid.shape, bool)
    for b, key in enumerate(keys):
        for z, y, x in np.argwhere(weight[b] > 0):
            cell = tuple(int(v) for v in np.floor((key * 10 + [x, y, z]) * 0.02 / 0.05 + 1e-6))
            if all(0 <= c < n for c, n in zip(cell, grid.shape)):
                (occupied if sdf[b, z, y, x] <= 0 else free)[cell] = True
    np.testing.assert_array_equal(grid.tsdf_occupied, occupied)
    np.testing.assert_array_equal(grid.tsdf_free, free)
    assert grid.blocks_beyond_bounds == 1
    assert occupied.any() and free.any()


def test_snapshot_round_trip_resumes_the_same_map(tmp_path):
    mapper = plane_mapper()
    mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    mapper.update_grid()
    save_snapshot(tmp_path, mapper, map_version=5)
    (tmp_path / ".tmp-999-9").mkdir()  # a snapshot whose writer was killed: ignored
    restored = plane_mapper()
    assert load_snapshot(tmp_path, restored).version == 5
    np.testing.assert_array_equal(restored.grid.states, mapper.grid.states)
    np.testing.assert_array_equal(restored.grid.distance_m, mapper.grid.distance_m)
    assert restored.grid.known_box()[0].tolist() == mapper.grid.known_box()[0].tolist()
    keys = mapper.tsdf.all_block_keys()
    np.testing.assert_array_equal(restored.tsdf.block_voxels(keys)[1], mapper.tsdf.block_voxels(keys)[1])
    assert restored.tsdf.active_block_count() == mapper.tsdf.active_block_count()
    assert not (tmp_path / ".tmp-999-9").exists()


def test_a_snapshot_of_other_map_settings_is_set_aside_whole_and_the_map_starts_empty(tmp_path, caplog):
    mapper = plane_mapper()
    mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    mapper.update_grid()
    saved = save_snapshot(tmp_path, mapper, map_version=5)
    files = sorted(p.name for p in saved.iterdir())
    other = Mapper(
        TsdfParams(block_count=2000, voxel_size_m=0.025, block_resolution=8),
        planning_cell_m=0.05,
        bounds_min_m=(-2, -2, -0.4),
        bounds_max_m=(2, 2, 3),
    )
    with caplog.at_level(logging.ERROR):
        resumed = load_snapshot(tmp_path, other)
    assert resumed.version is None and len(resumed.set_aside) == 1
    moved = resumed.set_aside[0]
    assert moved.name.startswith(f"{saved.name}.other-settings-") and not saved.exists()
    assert sorted(p.name for p in moved.iterdir()) == files  # kept whole, for a person to restore
    assert "was made with other map settings" in caplog.text and str(moved) in caplog.text
    assert other.tsdf.active_block_count() == 0
    assert load_snapshot(tmp_path, plane_mapper()).version is None  # the aside one is not tried again


def test_no_snapshot_means_a_fresh_map(tmp_path):
    resumed = load_snapshot(tmp_path, plane_mapper())
    assert resumed.version is None and resumed.set_aside == []


def test_grid_must_align_with_tsdf_blocks():
    with pytest.raises(ValueError, match="whole number"):
        PlanningGrid(
            bounds_min_m=(0, 0, 0), bounds_max_m=(1, 1, 1), cell_size_m=0.05, tsdf_voxel_m=0.02, block_resolution=16
        )


def test_unique_rows_matches_numpy():
    from services.mapper.tsdf import unique_rows

    keys = np.random.default_rng(0).integers(-3000, 3000, (5000, 3)).astype(np.int32)
    keys = np.concatenate([keys, keys[:100]])
    np.testing.assert_array_equal(unique_rows(keys), np.unique(keys, axis=0))


@pytest.mark.parametrize("damage", ["truncate the TSDF", "garble the grid", "drop the metadata"])
def test_a_damaged_newest_snapshot_is_set_aside_and_the_one_before_resumed(tmp_path, damage, caplog):
    mapper = plane_mapper()
    mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    mapper.update_grid()
    older = save_snapshot(tmp_path, mapper, map_version=7)
    newest = save_snapshot(tmp_path, mapper, map_version=8)
    if damage == "truncate the TSDF":
        data = (newest / "tsdf.npz").read_bytes()
        (newest / "tsdf.npz").write_bytes(data[: len(data) // 2])
    elif damage == "garble the grid":
        (newest / "grid.npz").write_bytes(b"\x00" * 100)
    else:
        (newest / "meta.json").unlink()
    (tmp_path / ".tmp-123-9").mkdir()
    (tmp_path / ".LATEST.tmp-123").write_text("snapshot-")
    restored = plane_mapper()
    with caplog.at_level("ERROR"):
        resumed = load_snapshot(tmp_path, restored)
    assert resumed.version == 7 and len(resumed.set_aside) == 1
    assert resumed.set_aside[0].name.startswith("snapshot-2.corrupt-") and resumed.set_aside[0].is_dir()
    assert not newest.exists() and older.exists() and not (tmp_path / ".tmp-123-9").exists()
    assert not (tmp_path / ".LATEST.tmp-123").exists()
    assert str(newest) in caplog.text and "could not be read" in caplog.text
    np.testing.assert_array_equal(restored.grid.states, mapper.grid.states)
    # Both damaged: an empty map, said so; what was set aside stays for a person to look at.
    (older / "grid.npz").write_bytes(b"garbage")
    empty = plane_mapper()
    with caplog.at_level("ERROR"):
        again = load_snapshot(tmp_path, empty)
    assert again.version is None and "starting with an empty map" in caplog.text
    assert empty.frames_integrated == 0 and len(list(tmp_path.glob("snapshot-*.corrupt-*"))) == 2
    assert load_snapshot(tmp_path, plane_mapper()).version is None  # set-aside ones are never read again
    for version in (9, 10, 11):  # and do not confuse the numbering or the pruning of old snapshots
        save_snapshot(tmp_path, mapper, map_version=version)
    assert load_snapshot(tmp_path, plane_mapper()).version == 11 and len(list(tmp_path.glob("snapshot-*"))) == 4


def test_a_snapshot_that_cannot_be_written_leaves_nothing_behind_and_says_why(tmp_path, monkeypatch):
    import errno
    import shutil
    from collections import namedtuple

    from services.mapper import snapshot

    mapper = plane_mapper()
    mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    mapper.update_grid()
    good = save_snapshot(tmp_path, mapper, map_version=3)
    usage = namedtuple("usage", "total used free")
    real_disk_usage = shutil.disk_usage
    monkeypatch.setattr(snapshot.shutil, "disk_usage", lambda _path: usage(5_000_000, 4_900_000, 100_000))
    with pytest.raises(OSError, match="MB free, a snapshot needs about") as full:
        save_snapshot(tmp_path, mapper, map_version=4)  # checked before writing: one clear sentence
    assert full.value.errno == errno.ENOSPC
    monkeypatch.setattr(snapshot.shutil, "disk_usage", real_disk_usage)

    def failing_savez(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(snapshot.np, "savez", failing_savez)  # the disk fills while writing
    with pytest.raises(OSError, match="No space left"):
        save_snapshot(tmp_path, mapper, map_version=5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["LATEST", good.name]  # no temporaries
    monkeypatch.undo()
    assert load_snapshot(tmp_path, plane_mapper()).version == 3


def test_a_disk_that_fills_while_the_tsdf_is_written_is_an_oserror_not_an_abort(small_disk):
    """Open3D's own VoxelBlockGrid.save aborted the process here (its file close throws through
    std::terminate: the soak's mapper died of it); TsdfMap.save writes the same npz with numpy."""
    import errno

    mapper = plane_mapper()
    mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    small_disk.fill()
    with pytest.raises(OSError) as full:
        mapper.tsdf.save(small_disk.path / "tsdf.npz")
    assert full.value.errno == errno.ENOSPC


def test_the_tsdf_is_written_in_open3ds_own_layout(tmp_path):
    mapper = plane_mapper()
    mapper.integrate_frame(plane_depth(), SCALE, CAMERA, np.eye(4), color_rgb=GREY)
    mapper.tsdf.save(tmp_path / "ours.npz")
    mapper.tsdf._grid.save(str(tmp_path / "open3d.npz"))  # Open3D's writer, as the reference
    with np.load(tmp_path / "ours.npz") as ours, np.load(tmp_path / "open3d.npz") as reference:
        assert sorted(ours.files) == sorted(reference.files)
        for name in reference.files:
            np.testing.assert_array_equal(ours[name], reference[name], err_msg=name)
    resumed = TsdfMap.load(tmp_path / "ours.npz", mapper.tsdf.params)
    assert resumed.active_block_count() == mapper.tsdf.active_block_count() > 0


def test_the_compiled_cast_sees_the_depth_open3d_casts_on_a_furnished_room(demo_dataset):
    """The CPU cast (raycast.py) against Open3D's own ray cast, the same map, the same blocks: they
    agree on which pixels see a surface and on its depth to about half a voxel."""
    import open3d.core as o3c

    from liftnav.images import decode_uint16_png
    from liftnav_tools.datasets import open_dataset

    dataset = open_dataset(demo_dataset)
    tsdf = TsdfMap(TsdfParams(block_count=60000, integrate_color=False))
    compared = 0
    for index in range(0, len(dataset), 3):
        frame = dataset[index]
        camera, pose = frame.intrinsics.matrix(), np.asarray(frame.world_from_camera)
        keys = tsdf.integrate(decode_uint16_png(frame.depth_png), frame.depth_scale_per_m, camera, pose)
        if index < 30 or index % 15:
            continue
        width, height = frame.intrinsics.width_px, frame.intrinsics.height_px
        ours = tsdf.raycast_depth(keys, camera, pose, width, height)
        blocks = o3c.Tensor(np.ascontiguousarray(keys, np.int32))
        theirs = tsdf._ray_cast(blocks, camera, pose, width, height, ["depth"])["depth"].numpy()[..., 0]
        theirs = np.where(np.isfinite(theirs), theirs, 0.0)
        agree = (ours > 0) == (theirs > 0)
        both = (ours > 0) & (theirs > 0)
        difference_m = np.abs(ours - theirs)[both]
        assert agree.mean() > 0.97 and both.mean() > 0.8
        assert np.median(difference_m) < 0.01 and np.percentile(difference_m, 95) < 0.03
        compared += 1
    assert compared >= 5
