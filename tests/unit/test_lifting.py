import numpy as np

from liftnav.geometry import look_at
from liftnav.messages import CameraIntrinsics
from services.lifter.frame_join import FrameJoiner
from services.lifter.lifting import CameraView, Observation, current_depth, lift_box, lift_detections, lift_pixels
from services.lifter.registry import ObjectRegistry, RegistryParams, cluster_points

CAMERA = CameraIntrinsics(width_px=160, height_px=120, fx_px=100.0, fy_px=100.0, cx_px=79.5, cy_px=59.5).matrix()


# These tests are about clustering: every cluster is confirmed at once (no evidence asked for).
CLUSTERING_ONLY = {"min_views": 1, "min_looks": 0, "min_support": 0.0, "missing_looks": 10**9, "empty_looks": 10**9}


def observation(point, label="tv", stamp_ns=0, camera=(0.0, 0.0, 1.4)) -> Observation:
    point = np.asarray(point, float)
    return Observation(label, 0.9, point, point - 0.1, point + 0.1, stamp_ns, np.asarray(camera, float))


def test_lifting_a_square_on_a_wall_gives_its_centre():
    # Camera at the origin looking along +x at a wall x = 3; a 20 x 20 px mask at the image centre.
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    depth = np.full((120, 160), 3.0)
    mask = np.zeros((120, 160), bool)
    mask[50:70, 70:90] = True
    point, low, high = lift_pixels(mask, depth, CAMERA, world_from_camera)
    np.testing.assert_allclose(point, [3.0, 0.0, 1.0], atol=0.02)
    assert low[1] < 0 < high[1] and low[2] < 1 < high[2]
    assert lift_pixels(mask, np.zeros_like(depth), CAMERA, world_from_camera) is None  # no depth: nothing


def test_median_rejects_boundary_depth_outliers():
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    depth = np.full((120, 160), 3.0)
    depth[50:70, 70:73] = 6.0  # the mask's left edge sees the background
    mask = np.zeros((120, 160), bool)
    mask[50:70, 70:90] = True
    point, _, _ = lift_pixels(mask, depth, CAMERA, world_from_camera)
    assert abs(point[0] - 3.0) < 0.01


def test_a_mask_that_sees_the_wall_behind_its_object_at_its_rim_and_between_its_legs_lifts_the_object():
    # A far chair, 20 x 20 px: its (dilated) mask's 2 px rim and 6 of its 16 inner rows see the
    # wall 2 m behind it (60 % of the mask); the chair's surfaces run from 3.0 to 3.3 m.
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    depth = np.full((120, 160), 5.0)
    depth[52:68, 72:88] = np.linspace(3.0, 3.3, 16)[:, None]
    depth[62:68, 72:88] = 5.2  # the floor and wall seen between its legs
    mask = np.zeros((120, 160), bool)
    mask[50:70, 70:90] = True
    point, low, high = lift_pixels(mask, depth, CAMERA, world_from_camera)
    assert 3.0 <= point[0] <= 3.3
    assert high[0] <= 3.31  # the box leaves out the wall


def test_a_mask_with_depth_only_at_its_rim_is_not_lifted():
    # A far tv seen through a door: no fused depth that far; the door's jamb bleeds into the
    # mask's rim. Its median would be a point on the jamb.
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    depth = np.zeros((120, 160))
    depth[:, 70:72] = 2.0
    mask = np.zeros((120, 160), bool)
    mask[50:70, 70:90] = True
    assert lift_pixels(mask, depth, CAMERA, world_from_camera) is None


def test_a_box_around_a_chair_seen_through_to_the_wall_lifts_the_chair_not_the_wall():
    # A 40 x 40 px box: a chair at 2.0-2.2 m fills 30 % of its central region (backrest and
    # seat); the rest of the box, centre included, sees the wall at 4 m (as a mask would have
    # left out). The median of the centre is the wall; the object is the chair.
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    depth = np.full((120, 160), 4.0)
    depth[40:56, 60:100] = np.linspace(2.0, 2.2, 16)[:, None]  # the backrest, the upper central rows
    box = np.zeros((120, 160), bool)
    box[30:90, 60:100] = True
    point, low, high = lift_box(box, depth, CAMERA, world_from_camera)
    assert 2.0 <= point[0] <= 2.2
    assert high[0] <= 2.21  # the box's extent leaves out the wall
    assert low[1] < 0 < high[1]


def test_a_box_on_a_flat_tv_spans_the_box_and_needs_central_depth():
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    depth = np.full((120, 160), 3.0)
    box = np.zeros((120, 160), bool)
    box[40:80, 50:110] = True
    point, low, high = lift_box(box, depth, CAMERA, world_from_camera)
    np.testing.assert_allclose(point, [3.0, 0.0, 1.0], atol=0.03)
    assert high[1] - low[1] > 1.2  # 60 px at 3 m over fx 100 = 1.8 m, 5th-95th percentile
    depth[50:70, 65:95] = 0  # no depth in the centre: not lifted, whatever the rim sees
    assert lift_box(box, depth, CAMERA, world_from_camera) is None


def test_box_only_detections_lift_by_the_box_rule():
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    depth = np.full((120, 160), 4.0)
    depth[40:56, 60:100] = 2.0
    view = CameraView(3, depth, CAMERA, world_from_camera)
    box = np.zeros((120, 160), bool)
    box[30:90, 60:100] = True
    (as_box,) = lift_detections([("chair", 0.4, box, True)], view)
    (as_mask,) = lift_detections([("chair", 0.4, box, False)], view)
    assert abs(as_box.point_world_m[0] - 2.0) < 0.01
    assert abs(as_mask.point_world_m[0] - 4.0) < 0.01  # a mask that says all of it is the object


def test_where_the_frame_sees_nearer_than_the_map_the_map_lags_and_lifts_nothing():
    # A table's top at 2.0 m fills a 40 x 40 px box. The map holds the table from poses since
    # corrected, 12 px short: there its depth is the wall at 2.12 m behind, within GAP_M of the
    # table, so the box's extent runs on to the wall. The frame's own depth sees the table there.
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    fused = np.full((120, 160), 2.0)
    fused[:, 88:] = 2.12
    frame = np.full((120, 160), 2.0)
    frame[:, 100:] = 2.12
    box = np.zeros((120, 160), bool)
    box[40:80, 60:100] = True
    (lagging,) = lift_detections([("dining table", 0.5, box, True)], CameraView(1, fused, CAMERA, world_from_camera))
    assert lagging.aabb_max_world_m[0] > 2.1  # the wall is in the table's box
    view = CameraView(1, fused, CAMERA, world_from_camera, frame_depth_m=frame)
    (current,) = lift_detections([("dining table", 0.5, box, True)], view)
    assert current.aabb_max_world_m[0] <= 2.01
    kept = current_depth(view)
    assert np.all(kept[:, 88:100] == 0) and np.all(kept[:, :88] == 2.0) and np.all(kept[:, 100:] == 2.12)


def test_the_map_lifts_where_the_frame_sees_farther_or_has_no_depth():
    # Farther: the camera sees through a place the map still holds (a thing taken away; the
    # registry's evidence reads that). No depth: a hole of the sensor, which fusion fills.
    fused = np.full((120, 160), 2.0, np.float32)
    frame = np.full((120, 160), 2.0, np.float32)
    frame[:, :40] = 3.5
    frame[:, 40:80] = 0.0
    frame[:, 80:] -= 0.08  # nearer than the map by less than the margin (0.088 m at 1.92 m): noise
    frame[:10, 80:] = 1.0  # and a row where the map lags
    kept = current_depth(CameraView(1, fused, CAMERA, np.eye(4), frame_depth_m=frame))
    assert kept.dtype == np.float32 and np.all(kept[:10, 80:] == 0)
    assert np.array_equal(kept[10:], fused[10:]) and np.array_equal(kept[:10, :80], fused[:10, :80])
    assert current_depth(CameraView(1, fused, CAMERA, np.eye(4))) is fused  # no frame depth: the map's


def test_an_observation_says_whether_the_frame_cut_its_mask():
    world_from_camera = look_at([0, 0, 1], [3, 0, 1])
    view = CameraView(7, np.full((120, 160), 3.0), CAMERA, world_from_camera)
    inside, at_border = np.zeros((120, 160), bool), np.zeros((120, 160), bool)
    inside[50:70, 70:90] = True
    at_border[50:70, 140:160] = True
    observations = lift_detections([("tv", 0.9, inside, False), ("couch", 0.9, at_border, False)], view)
    assert [o.cut_by_frame for o in observations] == [False, True]


def test_noisy_blob_becomes_one_instance_near_its_centre():
    rng = np.random.default_rng(0)
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    centre = np.array([2.0, 1.0, 0.5])
    registry.add([observation(centre + rng.normal(scale=0.05, size=3)) for _ in range(40)])
    registry.add([observation(rng.uniform(-5, 5, size=3))])  # a lone outlier: noise, not an object
    instances = registry.instances()
    assert len(instances) == 1
    np.testing.assert_allclose(instances[0].centroid_world_m, centre, atol=0.03)
    assert instances[0].observations == 40


def test_two_blobs_two_instances_and_ids_stay_stable_as_they_grow():
    rng = np.random.default_rng(1)
    registry = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    a, b = np.array([0.0, 0.0, 1.0]), np.array([3.0, 0.0, 1.0])
    registry.add([observation(p + rng.normal(scale=0.05, size=3), label="chair") for p in [a] * 10 + [b] * 10])
    ids = {tuple(np.round(i.centroid_world_m)): i.id for i in registry.instances()}
    assert len(ids) == 2
    for _ in range(5):
        registry.add([observation(p + rng.normal(scale=0.05, size=3), label="chair") for p in (a, b)])
    assert {tuple(np.round(i.centroid_world_m)): i.id for i in registry.instances()} == ids


def test_merging_clusters_keep_the_larger_ones_id():
    registry = ObjectRegistry(RegistryParams(eps_m=0.3, min_samples=3, **CLUSTERING_ONLY))
    # each observation from a frame of its own (one frame showing two couches apart would keep them two)
    registry.add([observation([0.0, 0, 0], "couch", stamp_ns=k) for k in range(10)]
                 + [observation([0.5, 0, 0], "couch", stamp_ns=10 + k) for k in range(3)])  # fmt: skip
    assert len(registry.instances()) == 2
    big_id = max(registry.instances(), key=lambda i: i.observations).id
    registry.add([observation([0.25, 0, 0], "couch", stamp_ns=20 + k) for k in range(3)])  # bridges the gap
    merged = registry.instances()
    assert len(merged) == 1 and merged[0].id == big_id


def test_history_is_bounded_per_label():
    registry = ObjectRegistry(RegistryParams(max_points_per_label=50, **CLUSTERING_ONLY))
    registry.add([observation([0.0, 0, 0])] * 200)
    assert registry.instances()[0].observations == 50


def test_cluster_points_of_nothing():
    assert len(cluster_points(np.zeros((0, 3)), eps_m=0.3, min_samples=3)) == 0


def test_frame_joiner_pairs_by_frame_id_and_drops_stale_items():
    joiner = FrameJoiner(max_pending=2)

    class Item:
        def __init__(self, frame_id):
            self.robot_id, self.frame_id = "r", frame_id

    assert joiner.add_detections(Item(1)) is None
    detections, depth = joiner.add_depth(Item(1))
    assert detections.frame_id == depth.frame_id == 1
    for frame_id in (2, 3, 4):
        joiner.add_detections(Item(frame_id))
    assert joiner.stale == 1
    assert joiner.add_depth(Item(2)) is None  # frame 2 was dropped as stale
    assert joiner.add_depth(Item(4)) is not None
