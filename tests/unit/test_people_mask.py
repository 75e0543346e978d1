"""People kept out of the map (services/mapper/people.py), on a synthetic view: a wall 3 m ahead,
a person 1.5 m ahead; detections made here as a detector sends them, a clock of the test's."""

import logging

import cv2
import numpy as np
import pytest

from liftnav.geometry import look_at
from liftnav.masks import crop_mask
from liftnav.messages import Detection, Detections
from services.mapper.people import FrameGeometry, PeopleMask, PeopleParams

W, H = 160, 120
CAMERA = np.array([[100.0, 0, 79.5], [0, 100.0, 59.5], [0, 0, 1]])
SCALE = 1000.0
PERSON_BOX = (70, 20, 90, 110)  # x0, y0, x1, y1: 1.5 m ahead, 0.2 m wide


class Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def view(yaw_deg: float = 0.0, *, person: bool = True) -> FrameGeometry:
    """The camera 1.4 m up, looking along +x turned by yaw_deg; the person stands on the axis of the
    unturned view, and the image shows them where they are in this one."""
    yaw = np.deg2rad(yaw_deg)
    eye = np.array([0.0, 0.0, 1.4])
    pose = look_at(eye, eye + [np.cos(yaw), np.sin(yaw), 0.0])
    depth = np.full((H, W), 3.0 * SCALE, np.uint16)
    if person:
        shift = int(round(np.tan(yaw) * CAMERA[0, 0]))  # the person moves left-right in the image as it turns
        x0, y0, x1, y1 = PERSON_BOX
        depth[y0:y1, max(x0 + shift, 0) : max(x1 + shift, 0)] = 1.5 * SCALE
    return FrameGeometry(depth, SCALE, CAMERA, pose)


def detections(frame_id: int, people: list[tuple], *, with_mask: bool = False) -> Detections:
    found = []
    for box in people:
        mask = None
        if with_mask:
            full = np.zeros((H, W), bool)
            full[box[1] : box[3], box[0] : box[2]] = True
            mask = crop_mask(full, box)
        found.append(Detection(label="person", score=0.9, box_xyxy_px=tuple(map(float, box)), mask=mask))
    return Detections(robot_id="r", frame_id=frame_id, stamp_ns=stamp(frame_id), width_px=W, height_px=H,
                      backend="test", detections=found)  # fmt: skip


def stamp(frame_id: int) -> int:
    return frame_id * 100_000_000  # 10 Hz


def person_pixels(geometry: FrameGeometry) -> np.ndarray:
    return geometry.depth == 1.5 * SCALE


def masks() -> tuple[PeopleMask, Clock]:
    clock = Clock()
    return PeopleMask(PeopleParams(), "r", clock=clock), clock


@pytest.mark.parametrize("with_mask", [False, True])
def test_a_frame_waits_for_its_detections_and_loses_its_persons_pixels_only(with_mask):
    people, clock = masks()
    frame = view()
    assert people.offer_frame(0, stamp(0), frame, "frame 0") == []  # held
    # a person about: it waits for the next frame's detections too (a second person missed here)
    assert people.offer_detections(detections(0, [PERSON_BOX], with_mask=with_mask)) == []
    clock.now_s += 0.25  # no next frame: past the look-ahead
    ((item, mask),) = people.due()
    assert item == "frame 0"
    assert mask[person_pixels(frame)].all()
    near = cv2.dilate(person_pixels(frame).astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    assert not (mask & ~near).any()  # the wall stays, but for a mask's edge (dilated 3 px)
    assert people.counts.frames_masked == 1


def test_a_person_missed_in_the_next_frame_is_kept_where_they_stand_as_the_camera_turns():
    people, clock = masks()
    people.offer_frame(0, stamp(0), view(), 0)
    people.offer_detections(detections(0, [PERSON_BOX]))
    turned = view(yaw_deg=8)
    people.offer_frame(1, stamp(1), turned, 1)
    ((item, _),) = people.offer_detections(detections(1, []))  # frame 0 goes: the next one's are in
    assert item == 0
    clock.now_s += 0.25  # frame 1, a person about, past the look-ahead
    ((item, mask),) = people.due()
    assert item == 1
    assert mask[person_pixels(turned)].mean() > 0.95  # where the turned camera sees them
    wall = ~person_pixels(turned)
    assert mask[wall].mean() < 0.05


def test_a_frame_the_detector_skipped_goes_when_it_answers_a_later_one():
    people, _ = masks()
    people.offer_frame(0, stamp(0), view(person=False), 0)
    people.offer_frame(1, stamp(1), view(person=False), 1)
    released = people.offer_detections(detections(1, []))
    assert [item for item, _ in released] == [0, 1]
    assert people.counts.frames_waited_out == 0


def test_a_frame_whose_detections_never_come_goes_after_the_wait_and_is_counted():
    people, clock = masks()
    people.offer_frame(0, stamp(0), view(), 0)
    clock.now_s += 0.5
    assert people.due() == []
    clock.now_s += 0.6
    ((item, mask),) = people.due()
    assert item == 0 and mask is None  # no one known: fused as it is
    assert people.counts.frames_waited_out == 1


def test_without_a_detector_frames_go_as_they_come_and_the_log_says_so(caplog):
    people, clock = masks()
    people.offer_frame(0, stamp(0), view(), 0)
    clock.now_s += 6.0  # no detections for longer than silent_after_s
    with caplog.at_level(logging.WARNING, logger="services.mapper.people"):
        released = people.offer_frame(1, stamp(1), view(), 1)
    assert [item for item, _ in released] == [0, 1] and all(mask is None for _, mask in released)
    assert "no detections for r in 5 s" in caplog.text
    with caplog.at_level(logging.WARNING, logger="services.mapper.people"):
        people.offer_detections(detections(2, []))
    assert "detections for r again" in caplog.text


def test_a_person_found_only_after_a_frame_was_fused_is_a_phantom_to_clear():
    people, _ = masks()
    first = view()
    people.offer_frame(0, stamp(0), first, 0)
    ((_, mask),) = people.offer_detections(detections(0, []))  # missed where they first showed
    assert mask is None
    people.offer_frame(1, stamp(1), view(), 1)
    people.offer_detections(detections(1, [PERSON_BOX]))
    (phantom,) = people.take_phantoms()
    np.testing.assert_allclose(phantom.world_from_camera, first.world_from_camera)
    kept = phantom.depth > 0
    assert kept.sum() >= 0.8 * person_pixels(first).sum()
    points, _ = phantom.points
    assert np.all(np.abs(points[kept][:, 0] - 1.5) < 0.05)  # the person's surface, not the wall 3 m away
    assert people.take_phantoms() == []


def test_masking_off_passes_every_frame_at_once():
    people = PeopleMask(PeopleParams(labels=()), "r")
    assert people.offer_frame(0, stamp(0), view(), "f") == [("f", None)]


def test_a_walking_person_missed_half_a_second_later_is_kept_out_where_their_walk_took_them():
    people, clock = masks()
    eye = np.array([0.0, 0.0, 1.4])
    pose = look_at(eye, eye + [1.0, 0.0, 0.0])

    def walking(frame_id: int) -> tuple[FrameGeometry, tuple]:
        """The person 7 px further right each frame (1.05 m/s across the view at 1.5 m)."""
        x0, y0, x1, y1 = PERSON_BOX
        box = (x0 + 7 * frame_id - 35, y0, x1 + 7 * frame_id - 35, y1)
        depth = np.full((H, W), 3.0 * SCALE, np.uint16)
        depth[box[1] : box[3], box[0] : box[2]] = 1.5 * SCALE
        return FrameGeometry(depth, SCALE, CAMERA, pose), box

    released = []
    for frame_id in (0, 1, 6):  # seen in frames 0 and 1, missed in frame 6
        geometry, box = walking(frame_id)
        released += people.offer_frame(frame_id, stamp(frame_id), geometry, frame_id)
        released += people.offer_detections(detections(frame_id, [box] if frame_id < 6 else []))
        clock.now_s += 0.25
        released += people.due()
    (mask,) = [m for item, m in released if item == 6]
    missed = person_pixels(walking(6)[0])
    assert mask is not None and mask[missed].mean() > 0.9  # carried 0.5 m along their walk
    assert not mask[:, :20].any()  # not the whole view: widened by 0.5 m/s, not by a walk each way
