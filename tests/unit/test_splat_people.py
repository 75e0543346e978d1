"""People stay out of the splat (services/splatter/people.py): a rendered frame of a world with a
person walking through, the person's pixels from the detections (the renderer's instance mask as the
sim detector gives it): no Gaussian is seeded on the person, and a keyframe waits for its detections
unless the detector skipped it or is silent."""

import numpy as np

from liftnav.geometry import look_at
from liftnav.masks import crop_mask
from liftnav.messages import Detection, Detections
from liftnav_tools.sim.render import Renderer, default_intrinsics
from liftnav_tools.sim.worlds import build_world
from services.splatter.people import PeopleFrames
from services.splatter.training import Trainer


def detections_of(instance: np.ndarray, person_id: int, frame_id: int = 7) -> Detections:
    mask = instance == person_id
    v, u = np.nonzero(mask)
    box = (float(u.min()), float(v.min()), float(u.max() + 1), float(v.max() + 1))
    person = Detection(label="person", score=0.9, box_xyxy_px=box, mask=crop_mask(mask, box))
    return Detections(robot_id="robot1", frame_id=frame_id, stamp_ns=1, width_px=mask.shape[1],
                      height_px=mask.shape[0], backend="sim", detections=[person])  # fmt: skip


def test_no_gaussian_is_seeded_on_a_person_the_detections_mark():
    world = build_world("demo+people=1")
    (walker,) = world.people
    x, y = walker.position_at(0.0)
    pose = look_at([x - 2.0, y, 1.2], [x, y, 1.0])
    intrinsics = default_intrinsics()
    frame = Renderer(world).render(pose, intrinsics, time_s=0.0)
    assert np.count_nonzero(frame.instance == walker.id) > 500  # the person fills part of the view
    people = PeopleFrames(("person",))
    people.on_detections(detections_of(frame.instance, walker.id))
    verdict = people.verdict(7, arrived_s=0.0, shape=frame.depth_m.shape)
    assert verdict.ready and verdict.mask.sum() >= np.count_nonzero(frame.instance == walker.id)

    def on_person(trainer: Trainer) -> int:
        means = trainer.gaussians.means.detach().numpy()
        near = np.linalg.norm(means[:, :2] - [x, y], axis=1) < walker.radius_m + 0.05
        return int(np.count_nonzero(near & (means[:, 2] > 0.1)))  # above the floor they stand on

    kept_out, fused = Trainer(downscale=4), Trainer(downscale=4)
    kept_out.add_keyframe(frame.rgb, frame.depth_m.astype(np.float32), intrinsics.matrix(), pose, verdict.mask)
    fused.add_keyframe(frame.rgb, frame.depth_m.astype(np.float32), intrinsics.matrix(), pose)
    assert on_person(fused) > 20 and on_person(kept_out) == 0
    kept_out.step(3)  # the person's pixels pull nothing: the step runs on the rest
    assert kept_out.iterations == 3 and kept_out.keyframes[0].ignored.any()


def test_a_keyframe_waits_for_its_detections_unless_the_detector_skipped_it_or_is_silent():
    now = [100.0]
    people = PeopleFrames(("person",), wait_s=1.0, silent_after_s=5.0, clock=lambda: now[0])
    people.on_detections(Detections(robot_id="r", frame_id=3, stamp_ns=1, width_px=8, height_px=6, backend="sim",
                                    detections=[]))  # fmt: skip
    assert people.verdict(3, 100.0, (6, 8)).ready and people.verdict(3, 100.0, (6, 8)).mask is None  # nobody
    assert not people.verdict(4, arrived_s=100.0, shape=(6, 8)).ready  # on its way
    now[0] = 101.5
    assert people.verdict(4, arrived_s=100.0, shape=(6, 8)).ready  # waited out
    assert people.verdict(2, arrived_s=101.5, shape=(6, 8)).ready  # skipped: a later frame was answered
    now[0] = 110.0
    assert people.verdict(9, arrived_s=110.0, shape=(6, 8)).ready  # the detector is silent
    assert people.status()["keyframes_unmasked"] == 3
    assert PeopleFrames(()).verdict(1, 0.0, (6, 8)).ready  # masking off
