"""People kept out of the splat, as the mapper keeps them out of the TSDF (services/mapper/people.py):
a keyframe's person pixels (each person's mask, dilated, or their box) neither seed Gaussians nor
pull the splat's colours or depths toward them.

The detector's answer for a keyframe has usually come by the time the optimiser takes it (keyframes
wait in a queue); one that has not is held up to `wait_s` since the frame arrived. A keyframe the
detector skipped (it answered a later frame), or any while it is silent (none for
`silent_after_s`: down, or not deployed), is trained as it is: counted, and the log says so once.
"""

import collections
import logging
import threading
import time
from dataclasses import dataclass

import cv2
import numpy as np

from liftnav.masks import dilated, full_mask
from liftnav.messages import Detections

log = logging.getLogger(__name__)

KEPT_FRAMES = 256  # detections kept per robot, by frame id


@dataclass(frozen=True)
class PeopleVerdict:
    """What the detections say of a keyframe: `ready` (False: wait for them), and the pixels to
    leave out (None: none, or nothing is known)."""

    ready: bool
    mask: np.ndarray | None = None


class PeopleFrames:
    def __init__(self, labels: tuple[str, ...], *, wait_s: float = 1.0, silent_after_s: float = 5.0,
                 clock=time.monotonic) -> None:  # fmt: skip
        self.labels, self.wait_s, self.silent_after_s, self._clock = tuple(labels), wait_s, silent_after_s, clock
        self._lock = threading.Lock()
        self._detections: collections.OrderedDict[int, Detections] = collections.OrderedDict()
        self._last_answer_s = -np.inf
        self._newest_answered = -1
        self._said_silent = False
        self.keyframes_masked = self.keyframes_unmasked = self.pixels_masked = 0

    def on_detections(self, detections: Detections) -> None:
        """The subscriber's: thread-safe."""
        with self._lock:
            self._detections[detections.frame_id] = detections
            while len(self._detections) > KEPT_FRAMES:
                self._detections.popitem(last=False)
            self._last_answer_s = self._clock()
            self._newest_answered = max(self._newest_answered, detections.frame_id)
            if self._said_silent:
                log.info("detections arrive again: people are kept out of the splat")
                self._said_silent = False

    def verdict(self, frame_id: int, arrived_s: float, shape: tuple[int, int]) -> PeopleVerdict:
        """For a keyframe that arrived at arrived_s (this clock's), of (height, width) pixels."""
        if not self.labels:
            return PeopleVerdict(True)
        with self._lock:
            detections = self._detections.get(frame_id)
            silent = self._clock() - self._last_answer_s > self.silent_after_s
            skipped = self._newest_answered > frame_id
        if detections is None:
            if not (silent or skipped) and self._clock() - arrived_s < self.wait_s:
                return PeopleVerdict(False)
            self.keyframes_unmasked += 1
            if silent and not self._said_silent:
                log.warning("no detections for %.0f s: keyframes are trained with whatever people they show",
                            self.silent_after_s)  # fmt: skip
                self._said_silent = True
            return PeopleVerdict(True)
        people = [d for d in detections.detections if d.label in self.labels]
        if not people:
            return PeopleVerdict(True)
        height, width = shape
        seen_w, seen_h = detections.width_px, detections.height_px
        mask = np.zeros((seen_h, seen_w), np.uint8)
        for person in people:
            mask |= full_mask(person.mask, person.box_xyxy_px, seen_w, seen_h).astype(np.uint8)
        if (seen_h, seen_w) != (height, width):
            mask = cv2.resize(mask, (width, height), interpolation=cv2.INTER_NEAREST)
        mask = dilated(mask)
        self.keyframes_masked += 1
        self.pixels_masked += int(mask.sum())
        return PeopleVerdict(True, mask)

    def status(self) -> dict:
        return {
            "labels": list(self.labels),
            "keyframes_masked": self.keyframes_masked,
            "keyframes_unmasked": self.keyframes_unmasked,
            "pixels_masked": self.pixels_masked,
        }
