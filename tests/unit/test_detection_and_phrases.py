import numpy as np
import pytest

from liftnav.map_grid import apply_slices
from liftnav.masks import crop_mask, full_mask
from liftnav.messages import ArrayBlob, MapSlices
from services.detector.sim_backend import SimDetectorParams, SimNoise, detect_instances
from services.gateway.phrases import resolve_label

EXACT = SimNoise(
    miss_probability=0, box_jitter_px=0, mask_jitter_px=0, label_confusion_probability=0, false_positives_per_frame=0
)


@pytest.mark.parametrize(
    "phrase, label",
    [
        ("go to the tv", "tv"),
        ("television", "tv"),
        ("Navigate to the sofa!", "couch"),
        ("the plant", "potted plant"),
        ("take me to the dining table", "dining table"),
        ("fridge", "refrigerator"),
        ("go to the TV set", "tv"),
    ],
)
def test_goal_phrases_resolve_to_coco_labels(phrase, label):
    assert resolve_label(phrase) == label


def test_unknown_phrases_resolve_to_nothing():
    assert resolve_label("go to the spaceship") is None
    assert resolve_label("tvs are great") is None  # whole words only


def test_sim_detector_finds_each_prompted_instance_with_its_exact_box_and_mask():
    instance = np.zeros((40, 60), np.uint16)
    instance[5:15, 10:30] = 7  # tv, 200 px
    instance[20:40, 0:10] = 3  # wall, not prompted
    instance[30:32, 50:52] = 9  # chair, too small
    exact = SimDetectorParams(min_area_px=10, noise=EXACT)
    detections = detect_instances(instance, {7: "tv", 3: "wall", 9: "chair"}, exact)
    assert [d.label for d in detections] == ["tv"]
    assert detections[0].box_xyxy_px == (10.0, 5.0, 30.0, 15.0)
    blob = crop_mask(detections[0].mask, detections[0].box_xyxy_px)
    assert blob.shape == (10, 20)
    np.testing.assert_array_equal(full_mask(blob, detections[0].box_xyxy_px, 60, 40), instance == 7)
    boxed = full_mask(None, (10.0, 5.0, 30.0, 15.0), 60, 40)
    assert boxed.sum() == 200


def free_3x2x2_map(distance_mm: int, max_distance_m: float) -> MapSlices:
    """A whole map of 3 x 2 x 2 free cells, all at one distance."""
    return MapSlices(
        robot_id="r",
        map_version=1,
        stamp_ns=0,
        origin_world_m=(0, 0, 0),
        cell_size_m=0.05,
        shape_xyz=(3, 2, 2),
        full=True,
        z_indices=[0, 1],
        slices=ArrayBlob.from_array(np.ones((2, 3, 2), np.uint8)),
        distance_mm=ArrayBlob.from_array(np.full((2, 3, 2), distance_mm, np.uint16)),
        max_distance_m=max_distance_m,
        unknown_is_occupied=True,
    )


def test_map_slices_assemble_full_then_partial_and_refuse_a_mismatch():
    full = free_3x2x2_map(1500, 2.0)
    grid = apply_slices(None, full)
    assert grid.states.shape == (3, 2, 2) and (grid.states == MapSlices.FREE).all()
    assert np.allclose(grid.distance_m, 1.5)
    partial = full.model_copy(
        update={
            "map_version": 2,
            "full": False,
            "z_indices": [1],
            "slices": ArrayBlob.from_array(np.full((1, 3, 2), 2, np.uint8)),
            "distance_mm": ArrayBlob.from_array(np.zeros((1, 3, 2), np.uint16)),
        }
    )
    grid = apply_slices(grid, partial)
    assert (grid.states[:, :, 1] == MapSlices.OCCUPIED).all() and (grid.states[:, :, 0] == MapSlices.FREE).all()
    moved = partial.model_copy(update={"origin_world_m": (1.0, 0, 0)})
    assert apply_slices(grid, moved) is None  # the planner then asks for the full map
    with pytest.raises(ValueError):
        apply_slices(grid, partial.model_copy(update={"z_indices": [5]}))


def test_a_patch_updates_its_cells_and_a_grown_grid_keeps_the_old_ones_as_unknown_space_around():
    full = free_3x2x2_map(500, 1.0)
    grid = apply_slices(None, full)
    # the grid grew by one cell towards -x and +y; a patch of one cell at x 1, y 2, z 1 of the new grid
    grown = full.model_copy(
        update={
            "map_version": 2,
            "full": False,
            "origin_world_m": (-0.05, 0, 0),
            "shape_xyz": (4, 3, 2),
            "z_indices": [1],
            "patch_xy_lo_cells": (1, 2),
            "slices": ArrayBlob.from_array(np.full((1, 1, 1), MapSlices.OCCUPIED, np.uint8)),
            "distance_mm": ArrayBlob.from_array(np.zeros((1, 1, 1), np.uint16)),
        }
    )
    after = apply_slices(grid, grown)
    assert after.states.shape == (4, 3, 2) and np.allclose(after.origin_world_m, (-0.05, 0, 0))
    assert (after.states[1:, :2] == MapSlices.FREE).all() and np.allclose(after.distance_m[1:, :2], 0.5)
    assert (after.states[0] == MapSlices.UNKNOWN).all() and (after.distance_m[0] == 0).all()
    assert after.states[1, 2, 1] == MapSlices.OCCUPIED and after.states[1, 2, 0] == MapSlices.UNKNOWN
    assert (grid.states == MapSlices.FREE).all()  # the map held before is not changed under its readers
    free_unknown = full.model_copy(update={"unknown_is_occupied": False})
    free_grown = grown.model_copy(update={"unknown_is_occupied": False})
    assert apply_slices(apply_slices(None, free_unknown), free_grown) is None
    with pytest.raises(ValueError):  # a patch that reaches past the grid
        apply_slices(grid, grown.model_copy(update={"patch_xy_lo_cells": (3, 3)}))
    with pytest.raises(ValueError):  # a "full" map that holds a part
        apply_slices(None, grown.model_copy(update={"full": True}))


def test_sim_noise_is_seeded_per_frame_and_not_zero_by_default():
    instance = np.zeros((120, 160), np.uint16)
    instance[20:80, 30:110] = 7
    labels = {7: "tv"}
    runs = [[detect_instances(instance, labels, SimDetectorParams(), frame_id=f) for f in range(200)] for _ in range(2)]
    assert [[d.box_xyxy_px for d in frame] for frame in runs[0]] == [
        [d.box_xyxy_px for d in frame] for frame in runs[1]
    ]
    frames = runs[0]
    tv = [d for frame in frames for d in frame if d.label == "tv"]
    assert 150 < len(tv) < 195  # about 10 % missed
    assert any(d.box_xyxy_px != (30.0, 20.0, 110.0, 80.0) for d in tv)  # jittered boxes
    assert any(d.label != "tv" for frame in frames for d in frame)  # confusions and false positives
    assert all(0.5 <= d.score <= 0.95 for frame in frames for d in frame)
    exact = detect_instances(instance, labels, SimDetectorParams(noise=EXACT), frame_id=3)
    assert [(d.label, d.box_xyxy_px) for d in exact] == [("tv", (30.0, 20.0, 110.0, 80.0))]
