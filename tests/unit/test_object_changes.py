"""The registry follows the room: an object whose place is seen empty goes missing, then is removed
or found again; one seen elsewhere meanwhile is the same object, moved (services/lifter/changes.py)."""

import numpy as np

from liftnav.geometry import invert_rigid, look_at, transform_points
from liftnav.messages import CameraIntrinsics
from services.lifter.lifting import CameraView, Observation
from services.lifter.registry import ObjectRegistry, RegistryParams
from services.lifter.store import RegistryStore

CAMERA = CameraIntrinsics(width_px=160, height_px=120, fx_px=60.0, fy_px=60.0, cx_px=79.5, cy_px=59.5).matrix()
PLACE_A_WORLD_M = np.array([2.0, -0.5, 1.0])
PLACE_B_WORLD_M = np.array([2.0, 0.6, 1.0])  # 1.1 m from A, both in every frame below
FRAME_S = 0.1


def view(i: int, places=(), wall_m: float = 2.5, unknown=()) -> CameraView:
    """Frame i: a camera sliding along y at x = 0 (5 cm a frame, back and forth), looking along +x
    at a wall wall_m ahead, the fused depth showing the 0.6 m boxes at `places` (their front face)
    and nothing (no depth) where the boxes at `unknown` would show."""
    y_m = 0.6 * np.sin(i / 8)
    world_from_camera = look_at([0.0, y_m, 1.0], [2.0, y_m, 1.0])
    depth_m = np.full((120, 160), wall_m)
    for place, value in [*((p, None) for p in places), *((p, 0.0) for p in unknown)]:
        corners = np.asarray(place) + 0.3 * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        camera = transform_points(invert_rigid(world_from_camera), corners)
        uv = camera[:, :2] / camera[:, 2:] @ CAMERA[:2, :2].T + CAMERA[:2, 2]
        (u0, v0), (u1, v1) = np.clip(uv.min(axis=0), 0, None).astype(int), uv.max(axis=0).astype(int) + 1
        front = np.minimum(depth_m[v0:v1, u0:u1], camera[:, 2].min())
        depth_m[v0:v1, u0:u1] = front if value is None else value
    return CameraView(int(i * FRAME_S * 1e9), depth_m, CAMERA, world_from_camera)


def seen(label: str, centre_world_m, frame: CameraView, rng) -> Observation:
    point = np.asarray(centre_world_m) + rng.normal(scale=0.03, size=3) - [0.3, 0, 0]
    low, high = point - [0, 0.3, 0.3], point + [0.1, 0.3, 0.3]
    return Observation(label, 0.8, point, low, high, frame.stamp_ns, frame.position_world_m)


def run(registry, frames: range, places: list, *, chair_world_m=None, fused=None, unknown=(), detected=True,
        seed=0) -> None:  # fmt: skip
    """The frames with a tv detected at each of `places` (and a chair that never moves); the fused
    depth shows the boxes at `fused` (default: the places, and the chair), none at `unknown`."""
    rng = np.random.default_rng(seed)
    shown = [*places, *([chair_world_m] if chair_world_m is not None else [])] if fused is None else fused
    for i in frames:
        frame = view(i, shown, unknown=unknown)
        observations = [seen("tv", place, frame, rng) for place in places] if detected else []
        if chair_world_m is not None:
            observations.append(seen("chair", chair_world_m, frame, rng))
        registry.add(observations, frame)


def kinds(registry: ObjectRegistry) -> list[tuple[str, int]]:
    return [(c.kind, c.object_id) for c in registry.new_changes]


def params() -> RegistryParams:
    return RegistryParams(visibility={"min_size_px": 8})


def test_an_object_taken_away_goes_missing_then_is_removed_with_the_evidence():
    registry = ObjectRegistry(params())
    run(registry, range(40), [PLACE_A_WORLD_M])
    (tv,) = registry.instances()
    assert kinds(registry) == [("appeared", tv.id)]
    registry.new_changes.clear()

    run(registry, range(40, 60), [])  # taken away: the wall behind it is seen through its place
    missing = [c for c in registry.new_changes if c.kind == "missing"]
    assert [c.object_id for c in missing] == [tv.id]
    assert (missing[0].stamp_ns - view(40).stamp_ns) / 1e9 <= 0.3  # 3 frames that see through it
    assert "the map sees through it in 3 of them" in missing[0].evidence
    (published,) = [i.message() for i in registry.instances()]
    assert published.state == "missing" and published.missing_since_ns == missing[0].stamp_ns

    run(registry, range(60, 120), [])
    assert registry.instances() == [] and kinds(registry)[-1] == ("removed", tv.id)
    assert "missing for" in registry.new_changes[-1].evidence


def test_an_object_still_in_the_map_goes_missing_only_after_a_second_of_frames_without_it():
    registry = ObjectRegistry(params())
    run(registry, range(40), [PLACE_A_WORLD_M])
    registry.new_changes.clear()
    run(registry, range(40, 47), [PLACE_A_WORLD_M], detected=False)  # 7 frames missed: the map still holds it
    run(registry, range(47, 50), [PLACE_A_WORLD_M])  # detected again: nothing happened
    assert registry.new_changes == [] and registry.instances()[0].message().state == "present"
    run(registry, range(50, 62), [PLACE_A_WORLD_M], detected=False)
    (missing,) = registry.new_changes
    assert missing.kind == "missing" and (missing.stamp_ns - view(50).stamp_ns) / 1e9 >= 1.0
    assert "not detected in the 11 frames over 1.0 s that showed its place" == missing.evidence


def test_a_missing_object_detected_at_its_place_again_is_found():
    registry = ObjectRegistry(params())
    run(registry, range(40), [PLACE_A_WORLD_M])
    run(registry, range(40, 55), [])
    frame = view(55, [PLACE_A_WORLD_M])
    assert registry.add([seen("tv", PLACE_A_WORLD_M, frame, np.random.default_rng(0))], frame)  # published at once
    (tv,) = registry.instances()
    assert [k for k, _ in kinds(registry)] == ["appeared", "missing", "found"]
    assert tv.message().state == "present"


def test_an_object_moved_keeps_its_id_and_a_static_one_is_never_reported_changed(tmp_path):
    registry = ObjectRegistry(params())
    chair_world_m = [2.0, 0.0, 0.5]
    run(registry, range(40), [PLACE_A_WORLD_M], chair_world_m=chair_world_m)
    tv = next(i for i in registry.instances() if i.label == "tv")
    registry.new_changes.clear()

    run(registry, range(40, 80), [PLACE_B_WORLD_M], chair_world_m=chair_world_m)  # the tv moved 1.1 m
    # its old place seen through first (missing), then the tv seen at B is it: never a second tv
    assert kinds(registry) == [("missing", tv.id), ("moved", tv.id)]
    moved = registry.new_changes[-1]
    assert np.linalg.norm(moved.from_world_m - tv.centroid_world_m) < 0.1
    assert np.linalg.norm(moved.position_world_m - PLACE_B_WORLD_M) < 0.45  # the seen face's side of it
    assert (moved.stamp_ns - view(40).stamp_ns) / 1e9 <= 2.0
    now = next(i for i in registry.instances() if i.label == "tv")
    assert now.id == tv.id and now.message().state == "present"
    assert all(np.linalg.norm(o.point_world_m - PLACE_A_WORLD_M) > 0.5 for o in registry.history("tv"))

    # It keeps its id across a restart, with the evidence weighed for it.
    store = RegistryStore(tmp_path / "registry.sqlite")
    store.save(registry)
    again = ObjectRegistry(params())
    store.load_into(again)
    assert [(i.id, i.label, i.missing_since_ns) for i in again.instances()] == [
        (i.id, i.label, None) for i in registry.instances()
    ]
    store.close()


def test_an_object_first_seen_where_the_map_always_held_something_is_new_not_the_missing_one_moved():
    registry = ObjectRegistry(params())
    run(registry, range(40), [PLACE_A_WORLD_M], fused=[PLACE_A_WORLD_M, PLACE_B_WORLD_M])  # B: never seen through
    (tv,) = registry.instances()
    registry.new_changes.clear()
    run(registry, range(40, 80), [PLACE_B_WORLD_M])  # A taken away; a tv now detected at B
    assert [k for k, _ in kinds(registry)] == ["missing", "appeared"]
    assert kinds(registry)[0] == ("missing", tv.id) and kinds(registry)[1][1] != tv.id


def test_an_object_first_seen_near_a_missing_one_where_no_frame_had_looked_is_it_moved():
    """B had no depth in every frame before (never looked at: a sink pushed out from the wall into
    a place the camera had not seen): the tv detected there, 1.1 m from A, is A's, moved."""
    registry = ObjectRegistry(params())
    run(registry, range(40), [PLACE_A_WORLD_M], unknown=[PLACE_B_WORLD_M])
    (tv,) = registry.instances()
    registry.new_changes.clear()
    run(registry, range(40, 80), [PLACE_B_WORLD_M])  # A taken away; a tv now detected at B
    assert kinds(registry) == [("missing", tv.id), ("moved", tv.id)]
    assert registry.new_changes[-1].evidence.endswith("where no frame had looked before")
    far = ObjectRegistry(params().model_copy(update={"moved_unseen_m": 1.0}))  # B beyond it: a new tv
    run(far, range(40), [PLACE_A_WORLD_M], unknown=[PLACE_B_WORLD_M])
    run(far, range(40, 80), [PLACE_B_WORLD_M])
    assert [k for k, _ in kinds(far)] == ["appeared", "missing", "appeared"]


def test_an_object_whose_place_was_seen_through_then_hidden_is_the_one_of_its_label_come_near():
    """A taken away and moved to B, in front of it: two frames see through A's place (fewer than
    make it missing), then the tv at B hides it. The tv at B is A's, moved: no second tv, and no
    tv left at a place no frame shows again."""
    registry = ObjectRegistry(params())
    run(registry, range(40), [PLACE_A_WORLD_M])
    (tv,) = registry.instances()
    registry.new_changes.clear()
    run(registry, range(40, 42), [])  # seen through twice
    blocker = PLACE_A_WORLD_M - [0.9, 0.0, 0.0]  # what hides A's place from here on (the tv at B, in the test)
    run(registry, range(42, 80), [PLACE_B_WORLD_M], fused=[PLACE_B_WORLD_M, blocker])
    assert kinds(registry) == [("moved", tv.id)]
    (now,) = registry.instances()
    assert now.id == tv.id and np.linalg.norm(now.centroid_world_m - PLACE_B_WORLD_M) < 0.45


def test_a_detection_that_sees_more_of_an_object_than_it_is_known_by_shows_it_at_its_place():
    """A table known by its top (close views from above), then seen whole from across the room:
    those detections are larger than the table's box and hold it, so its place is not shown
    empty (a miss streak would hold it, and the whole table would become a second one). One of
    the same size 0.5 m beside its place does not show it there."""
    registry, rng = ObjectRegistry(params()), np.random.default_rng(0)

    def table(frame, low_world_m, high_world_m) -> Observation:
        point = np.array([PLACE_A_WORLD_M[0] - 0.3, PLACE_A_WORLD_M[1], high_world_m[2]]) + rng.normal(0, 0.01, 3)
        return Observation("dining table", 0.8, point, np.asarray(low_world_m), np.asarray(high_world_m),
                           frame.stamp_ns, frame.position_world_m)  # fmt: skip

    top_low, top_high = PLACE_A_WORLD_M + [-0.3, -0.3, 0.2], PLACE_A_WORLD_M + [0.3, 0.3, 0.3]
    whole_low = PLACE_A_WORLD_M - 0.3
    for i in range(30):
        frame = view(i, [PLACE_A_WORLD_M])
        registry.add([table(frame, top_low, top_high)], frame)
    (known,) = registry.instances()
    assert known.confirmed and known.aabb_min_world_m[2] > PLACE_A_WORLD_M[2]
    for i in range(30, 45):
        frame = view(i, [PLACE_A_WORLD_M])
        registry.add([table(frame, whole_low, top_high)], frame)
        assert registry.instances()[0].missed == 0
    registry.flush()
    (whole,) = registry.instances()
    assert whole.id == known.id and whole.observations == 45 and registry.new_changes[-1].kind == "appeared"

    beside = np.array([0.0, 0.5, 0.0])
    frame = view(45, [PLACE_A_WORLD_M])
    registry.add([table(frame, whole.aabb_min_world_m + beside, whole.aabb_max_world_m + beside)], frame)
    assert registry.instances()[0].missed == 1
