"""Objects must earn their place: views, negative evidence from the fused depth, fading."""

import dataclasses
import sqlite3

import numpy as np
import pytest

from liftnav.geometry import look_at
from liftnav.messages import CameraIntrinsics
from services.lifter.lifting import CameraView, Observation
from services.lifter.registry import ObjectRegistry, RegistryParams
from services.lifter.store import RegistryStore
from services.lifter.visibility import VisibilityParams, place_evidence, should_see
from tests.unit.test_lifting import CLUSTERING_ONLY

CAMERA = CameraIntrinsics(width_px=160, height_px=120, fx_px=100.0, fy_px=100.0, cx_px=79.5, cy_px=59.5).matrix()
TV_WORLD_M = np.array([2.0, 0.0, 1.0])  # a 0.6 m box, 2 m in front of the cameras below
HALF_SIDE_M = 0.3
PHANTOM_WORLD_M = np.array([2.0, 0.7, 1.0])


def view(y_m: float, wall_depth_m: float = 2.5) -> CameraView:
    """A camera on the line x = 0 looking along +x, a wall wall_depth_m ahead (z-depth)."""
    world_from_camera = look_at([0.0, y_m, 1.0], [2.0, y_m, 1.0])
    return CameraView(0, np.full((120, 160), wall_depth_m), CAMERA, world_from_camera)


def seen(label: str, centre_world_m: np.ndarray, frame: CameraView, stamp_ns: int, rng) -> Observation:
    point = centre_world_m + rng.normal(scale=0.03, size=3) - [HALF_SIDE_M, 0, 0]  # the face the camera sees
    return Observation(
        label,
        0.8,
        point,
        point - [0, HALF_SIDE_M, HALF_SIDE_M],
        point + [0.1, HALF_SIDE_M, HALF_SIDE_M],
        stamp_ns,
        frame.position_world_m,
    )


STREAM = [view(y) for y in np.linspace(-0.6, 0.6, 24)]  # 24 frames, 5 cm apart: 5 views of 0.25 m


def drive(registry: ObjectRegistry, passes: int, *, phantom_frame: int | None = 5, tv_present=True, seed=0) -> None:
    """The stream driven `passes` times: the tv detected in 9 of 10 frames (when present); a false
    positive in one frame, the same every pass (a real detector's repeat on the same view)."""
    rng = np.random.default_rng(seed)
    first_ns = registry.now_ns + 10**8 if registry.now_ns else 0  # the registry's clock goes on
    for n in range(passes):
        for i, frame in enumerate(STREAM):
            stamp_ns = first_ns + (n * len(STREAM) + i) * 10**8  # 10 frames a second
            observations = []
            if tv_present and rng.random() < 0.9:
                observations.append(seen("tv", TV_WORLD_M, frame, stamp_ns, rng))
            if i == phantom_frame:
                observations.append(seen("person", PHANTOM_WORLD_M, frame, stamp_ns, np.random.default_rng(i)))
            registry.add(observations, dataclasses.replace(frame, stamp_ns=stamp_ns))
        registry.flush()


def box(centre, half=HALF_SIDE_M):
    centre = np.asarray(centre, float)
    return centre - half, centre + half


@pytest.mark.parametrize(
    "centre, depth_m, expected",
    [
        (TV_WORLD_M, 2.5, True),  # in front, nothing in the way
        (TV_WORLD_M, 0.8, False),  # a surface 0.8 m ahead hides it
        (TV_WORLD_M, 0.0, False),  # no fused depth there: no evidence
        ([-2.0, 0.0, 1.0], 2.5, False),  # behind the camera
        ([2.0, 2.5, 1.0], 2.5, False),  # outside the image
        ([2.0, 1.4, 1.0], 2.5, False),  # in the border band, where detectors cut objects off
        ([12.0, 0.0, 1.0], 13.0, False),  # 0.6 m at 12 m is 5 px: too small to be detected
    ],
)
def test_which_boxes_a_view_should_show(centre, depth_m, expected):
    low, high = box(centre)
    assert should_see(low, high, view(0.0, depth_m), VisibilityParams()).tolist() == [expected]


def test_a_thin_thing_taken_off_a_wall_is_seen_through_in_the_frames_depth_before_the_map_follows():
    """A tv on a wall 2.5 m ahead, its lifted box (2.4-2.49 m) reaching within a centimetre of the
    wall, taken away: the map (fused depth) still shows its face, the frame's own depth the wall,
    beyond the map's surface. Seen through with the frame's depth, not with the map's alone; a
    frame whose own depth is unknown, or where the tv still stands (its face 2 cm off the map's:
    noise), says nothing more than the map."""
    low, high = np.array([2.4, -0.6, 0.7]), np.array([2.49, 0.6, 1.3])
    stale = np.full((120, 160), 2.4)
    cases = ((None, False), (np.full((120, 160), 2.5), True), (np.zeros((120, 160)), False),
             (np.full((120, 160), 2.42), False))  # fmt: skip
    for frame_depth_m, expected in cases:
        now = dataclasses.replace(view(0.0), depth_m=stale, frame_depth_m=frame_depth_m)
        evidence = place_evidence(low, high, now, VisibilityParams())
        assert evidence.shown.tolist() == [True] and evidence.through.tolist() == [expected], frame_depth_m
        kept = now.downsampled(80)  # as the registry keeps past frames: the frame's depth with them
        assert place_evidence(low, high, kept, VisibilityParams()).through.tolist() == [expected]


def test_a_chair_whose_thin_struts_are_a_few_pixels_of_the_frame_is_not_seen_through():
    """A chair 2 m ahead (its box 1.7-2.3 m), the map showing its face: in the frame's own depth
    its struts are one pixel column in four at 1.72 m, the wall at 2.5 m between them. The frame's
    median would see through it (the 7-Scenes kitchen's chairs went missing so, one coming back
    as a second chair); its nearest pixels do not. Taken away, the frame shows the wall only."""
    low, high = box(TV_WORLD_M)
    struts = np.full((120, 160), 2.5)
    struts[:, ::4] = 1.72
    for frame_depth_m, expected in ((struts, False), (np.full((120, 160), 2.5), True)):
        now = dataclasses.replace(view(0.0), depth_m=np.full((120, 160), 1.7), frame_depth_m=frame_depth_m)
        assert place_evidence(low, high, now, VisibilityParams()).through.tolist() == [expected]


def test_a_false_positive_replayed_any_number_of_times_never_becomes_an_object():
    registry = ObjectRegistry(RegistryParams())
    drive(registry, 1)
    after_one = [(i.id, i.label) for i in registry.instances()]
    assert after_one == [(1, "tv")]
    tv = registry.instances()[0]
    assert tv.views >= 3 and tv.looks >= len(STREAM) - 4 and tv.support > 0.8
    drive(registry, 40)
    assert [(i.id, i.label) for i in registry.instances()] == after_one
    assert registry.rejected >= 1 and registry.faded == 0
    assert all(o.label == "tv" for o in registry.history("tv"))

    # Without the evidence, the same stream makes the repeat an object after three passes.
    blind = ObjectRegistry(RegistryParams(**CLUSTERING_ONLY))
    drive(blind, 3)
    assert {i.label for i in blind.instances()} == {"tv", "person"}


def test_an_object_that_is_no_longer_there_goes_missing_is_removed_logged_and_recorded(tmp_path, caplog):
    registry = ObjectRegistry(RegistryParams())
    store = RegistryStore(tmp_path / "registry.sqlite")
    drive(registry, 2, phantom_frame=None)
    store.save(registry)
    (tv,) = registry.instances()
    with caplog.at_level("INFO"):
        drive(registry, 3, phantom_frame=None, tv_present=False)  # the tv was taken away: 7 s of frames
    assert registry.instances() == [] and registry.faded == 1 and registry.history("tv") == []
    assert f"object {tv.id} (tv) missing" in caplog.text and f"object {tv.id} (tv) removed" in caplog.text
    store.save(registry)
    assert [(row[0], row[1]) for row in store.removals()] == [(tv.id, "tv")]
    assert "missing for" in store.removals()[0][3]
    store.close()
    with sqlite3.connect(tmp_path / "registry.sqlite") as db:
        assert db.execute("SELECT COUNT(*) FROM observations WHERE label = 'tv'").fetchone() == (0,)
    drive(registry, 1, phantom_frame=None)  # it comes back: a new object, with a new id
    assert [(i.id, i.label) for i in registry.instances()] == [(tv.id + 1, "tv")]


def test_an_occluded_object_keeps_its_support():
    registry = ObjectRegistry(RegistryParams())
    drive(registry, 1, phantom_frame=None)
    (tv,) = registry.instances()
    looks = tv.looks
    for frame in STREAM:  # something stands between the cameras and the tv
        registry.add([], view(float(frame.position_world_m[1]), wall_depth_m=0.8))
    assert registry.instances()[0].looks == looks and registry.instances()[0].id == tv.id


def test_candidates_and_their_evidence_survive_a_restart(tmp_path):
    registry = ObjectRegistry(RegistryParams(min_looks=100))  # nothing judged yet: all candidates
    drive(registry, 1, phantom_frame=None)
    (candidate,) = registry.clusters()
    assert registry.instances() == [] and candidate.id < 0 and candidate.looks > 0
    store = RegistryStore(tmp_path / "registry.sqlite")
    store.save(registry)
    store.close()
    restored = ObjectRegistry(RegistryParams(min_looks=100))
    RegistryStore(tmp_path / "registry.sqlite").load_into(restored)
    (again,) = restored.clusters()
    assert (again.id, again.looks, again.views, again.confirmed) == (
        candidate.id,
        candidate.looks,
        candidate.views,
        False,
    )
    assert again.support == pytest.approx(candidate.support)
    assert len(restored.history("tv")) == len(registry.history("tv"))
    assert restored.history("tv")[0].camera_world_m is not None


def test_a_registry_file_from_before_the_evidence_opens_with_its_objects(tmp_path, caplog):
    path = tmp_path / "registry.sqlite"
    with sqlite3.connect(path) as db:  # the schema as the lifter wrote it before
        db.executescript(
            """
            CREATE TABLE instances (id INTEGER PRIMARY KEY, label TEXT NOT NULL, centroid TEXT NOT NULL,
                aabb_min TEXT NOT NULL, aabb_max TEXT NOT NULL, score REAL NOT NULL,
                observations INTEGER NOT NULL, first_seen_ns INTEGER NOT NULL, last_seen_ns INTEGER NOT NULL);
            CREATE TABLE observations (seq INTEGER PRIMARY KEY AUTOINCREMENT, label TEXT NOT NULL,
                score REAL NOT NULL, x REAL, y REAL, z REAL, min_x REAL, min_y REAL, min_z REAL,
                max_x REAL, max_y REAL, max_z REAL, stamp_ns INTEGER NOT NULL);
            CREATE TABLE meta (key TEXT PRIMARY KEY, value INTEGER NOT NULL);
            INSERT INTO meta VALUES ('next_id', 2), ('version', 7);
            INSERT INTO instances VALUES (1, 'tv', '2,0,1', '1.7,-0.3,0.7', '2.3,0.3,1.3', 0.8, 3, 1, 3);
            """
        )
        db.executemany(
            "INSERT INTO observations (label, score, x, y, z, min_x, min_y, min_z, max_x, max_y, max_z, stamp_ns)"
            " VALUES ('tv', 0.8, ?, 0, 1, 1.7, -0.3, 0.7, 2.3, 0.3, 1.3, ?)",
            [(1.7 + 0.01 * i, i) for i in range(3)],
        )
    registry = ObjectRegistry(RegistryParams())
    with caplog.at_level("INFO"):
        store, count, moved = RegistryStore.open(path, registry)
    assert "3 stored observations predate camera positions" in caplog.text
    assert (count, moved) == (1, None)
    assert [(i.id, i.label, i.confirmed) for i in registry.instances()] == [(1, "tv", True)]
    assert registry.history("tv")[0].camera_world_m is None
    drive(registry, 1, phantom_frame=None)  # it goes on from there: the stored tv keeps its id
    assert [i.id for i in registry.instances()] == [1]
    store.save(registry)
    store.close()


def test_the_pretrained_models_rules_keep_an_object_seen_in_a_quarter_of_its_frames_and_drop_a_one_frame_phantom():
    # MB3-CenterNet's rules (its metadata): a real object at score ~0.3 flickers (7-Scenes' sink is
    # detected in a quarter of the frames that show it); a phantom is seen once, from one place
    # (one view is enough for this model: a robot standing still sees).
    from services.detector.centernet_backend import PRETRAINED_MODEL_PATH, CenterNetDetector
    from services.lifter.evidence import registry_params_for

    rules = CenterNetDetector(PRETRAINED_MODEL_PATH).evidence
    registry = ObjectRegistry(registry_params_for(RegistryParams(), rules, set()))
    rng = np.random.default_rng(3)
    for i, frame in enumerate(STREAM):
        observations = [seen("tv", TV_WORLD_M, frame, i * 10**8, rng)] if i % 4 == 0 else []
        observations += [seen("person", PHANTOM_WORLD_M, frame, i * 10**8, rng)] * 3 if i == 5 else []
        registry.add(observations, frame)
    registry.flush()
    assert [i.label for i in registry.instances()] == ["tv"]
    assert registry.rejected == 1  # the phantom: a candidate (3 observations of one frame), then rejected
