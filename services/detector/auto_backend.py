"""The `auto` detector backend (the default): per frame, the `sim` backend where the frame carries
a renderer's instance image (LiftNav's own worlds), the pretrained `centernet` model otherwise
(cameras, recordings, bags). Which one serves a robot is logged when it starts or changes. When
the pretrained model is missing, rendered worlds still work and every other frame is dropped with
the sentence that says how to make the model (logged at start too): never a silent fallback."""

import logging

from liftnav.messages import RGBDFrame
from liftnav.service_runtime import Unusable
from services.detector import centernet_backend, sim_backend

log = logging.getLogger(__name__)


class AutoBackend:
    name = "auto"

    def __init__(self, sim, pretrained, missing_reason: str | None = None) -> None:
        self.sim, self.pretrained, self.missing_reason = sim, pretrained, missing_reason
        self.engine = "sim + " + (pretrained.engine if pretrained else "no pretrained model")
        self.device = pretrained.device if pretrained else sim.device
        self.chosen: dict[str, str] = {}  # robot id -> the backend that served its last frame

    def for_frame(self, frame: RGBDFrame):
        """The backend for this frame; ValueError (the frame is dropped) when it is the missing model."""
        backend = self.sim if frame.instance_png is not None else self.pretrained
        if backend is None:
            raise ValueError(f"the frame has no instance image and {self.missing_reason}")
        if self.chosen.get(frame.robot_id) != backend.name:
            why = "carry a renderer's instance image" if backend is self.sim else "carry no instance image"
            log.info("robot %s: frames %s: detecting with the %s backend", frame.robot_id, why, backend.name)
            self.chosen[frame.robot_id] = backend.name
        return backend

    def detect(self, frame: RGBDFrame):
        return self.for_frame(frame).detect(frame)


def from_settings(settings) -> AutoBackend:
    sim = sim_backend.from_settings(settings)
    try:
        return AutoBackend(sim, centernet_backend.from_settings(settings))
    except Unusable as exc:
        log.warning("auto backend: %s; frames without instance images will be dropped until it is there", exc)
        return AutoBackend(sim, None, str(exc))
