"""The lifter service on frames it is given: what it cannot lift it counts in its status."""

import numpy as np
import pytest

from liftnav.bus import ZenohSettings, open_session
from liftnav.geometry import look_at
from liftnav.messages import ArrayBlob, CameraIntrinsics, Detection, Detections, FusedDepth
from services.lifter.service import LifterService
from services.lifter.settings import LifterSettings

INTRINSICS = CameraIntrinsics(width_px=160, height_px=120, fx_px=100.0, fy_px=100.0, cx_px=79.5, cy_px=59.5)


@pytest.fixture
def session():
    session = open_session(ZenohSettings())
    try:
        yield session
    finally:
        session.close()


def lifted(session, depth_m: np.ndarray, found: list[Detection], frame_depth_mm: np.ndarray | None = None):
    """A lifter that was given one frame: its fused depth (a camera 1 m up looking along +x), the
    frame's own depth where given, and its detections."""
    pose = look_at([0, 0, 1], [3, 0, 1]).tolist()
    frame_depth = None if frame_depth_mm is None else ArrayBlob.from_array(frame_depth_mm)
    fused = FusedDepth(robot_id="robot1", frame_id=7, stamp_ns=123, world_from_camera=pose, intrinsics=INTRINSICS,
                       depth_m=ArrayBlob.from_array(depth_m), frame_depth_mm=frame_depth)  # fmt: skip
    detections = Detections(robot_id="robot1", frame_id=7, stamp_ns=123, width_px=160, height_px=120, backend="sim",
                            detections=found)  # fmt: skip
    service = LifterService(LifterSettings(), session)
    service._lift(detections, fused)
    return service


def test_a_detection_with_depth_only_at_its_masks_rim_is_counted_not_lifted(session):
    # A wall at 3 m, and beside it a far tv the fused depth does not reach but for the 2 px of
    # the wall's edge its box covers.
    depth = np.zeros((120, 160), np.float32)
    depth[:, :72] = 3.0
    service = lifted(session, depth, [Detection(label="couch", score=0.9, box_xyxy_px=(20, 50, 40, 70)),
                                      Detection(label="tv", score=0.9, box_xyxy_px=(70, 50, 90, 70))])  # fmt: skip
    assert service.status()["detections_not_lifted"] == 1
    assert [o.label for o in service.registry.history("couch") + service.registry.history("tv")] == ["couch"]


def test_a_person_is_never_lifted_into_the_registry(session):
    """The mapper keeps people out of the map: the depth under a person's box is the wall behind."""
    depth = np.full((120, 160), 3.0, np.float32)
    service = lifted(session, depth, [Detection(label="person", score=0.9, box_xyxy_px=(60, 10, 80, 110)),
                                      Detection(label="chair", score=0.9, box_xyxy_px=(20, 60, 40, 90))])  # fmt: skip
    assert service.status()["people_not_lifted"] == 1
    assert service.registry.history("person") == [] and len(service.registry.history("chair")) == 1


def test_the_frames_own_depth_of_another_size_is_dropped_with_a_sentence(session, caplog):
    depth = np.full((120, 160), 3.0, np.float32)
    chair = [Detection(label="chair", score=0.9, box_xyxy_px=(20, 60, 40, 90))]
    service = lifted(session, depth, chair, frame_depth_mm=np.full((60, 80), 3000, np.uint16))
    assert service.registry.history("chair") == []
    assert "the frame's depth (60, 80) does not match the detections' image" in caplog.text
    kept = lifted(session, depth, chair, frame_depth_mm=np.full((120, 160), 3000, np.uint16))
    (view,) = kept.registry._recent_views
    assert np.allclose(view.frame_depth_m, 3.0) and len(kept.registry.history("chair")) == 1
