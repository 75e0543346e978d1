"""Detector bus wiring: rgbd frames in, detections out (on the frame's own robot namespace)."""

import logging

import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, Inbox, declare_presence, declare_status, put, subscribe
from liftnav.masks import crop_mask
from liftnav.messages import Detection, Detections, RGBDFrame
from liftnav.service_runtime import handle_safely
from services.detector.backends import load_backend
from services.detector.pacing import RatePacer
from services.detector.settings import DetectorSettings

log = logging.getLogger(__name__)


class DetectorService:
    def __init__(self, settings: DetectorSettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session
        self.counters = BusCounters()
        self.inbox = Inbox({"frame": settings.frame_queue})
        self.pacer = RatePacer(settings.max_rate_hz)

    def run(self, stop) -> None:
        self.backend = load_backend(self.settings)  # weights load here, never at import
        declared = [
            subscribe(
                self.session,
                keys.rgbd(self.settings.robots),
                RGBDFrame,
                lambda _k, m: self.inbox.put("frame", m),
                self.counters,
            ),
            declare_presence(self.session, "detector"),
            declare_status(self.session, "detector", self.status),
        ]
        log.info("detector (%s backend) ready for robots %r", self.backend.name, self.settings.robots)
        try:
            while not stop.is_set():
                item = self.inbox.get(timeout_s=0.01 if self.pacer.holding else 0.1)
                if item is not None:
                    self.pacer.offer(item[1])
                for frame in self.pacer.due():
                    handle_safely(self._on_frame, frame, what="a frame")
        finally:
            for entity in declared:
                entity.undeclare()

    def status(self) -> dict:
        return {
            "robot_id": self.settings.robots,
            "device": self.backend.device,
            "backend": self.backend.name,
            "engine": self.backend.engine,
            "frames_coalesced": self.inbox.dropped["frame"],
            "max_rate_hz": self.settings.max_rate_hz,
            "frames_skipped_for_rate": self.pacer.skipped,
            "detection_rate_hz": self.pacer.rate_hz(),
            **self.counters.as_dict(),
        }

    def _on_frame(self, frame: RGBDFrame) -> None:
        key = keys.rgbd(frame.robot_id)
        try:
            backend = self.backend.for_frame(frame)
            (height, width), found = backend.detect(frame)
        except ValueError as exc:
            self.counters.count("dropped", key)
            log.warning("dropped frame %d on %s: %s", frame.frame_id, key, exc)
            return
        detections = [
            Detection(
                label=d.label,
                score=d.score,
                box_xyxy_px=d.box_xyxy_px,
                mask=None if d.mask is None else crop_mask(d.mask, d.box_xyxy_px),
            )
            for d in found
        ]
        message = Detections(
            robot_id=frame.robot_id,
            frame_id=frame.frame_id,
            stamp_ns=frame.stamp_ns,
            width_px=width,
            height_px=height,
            backend=backend.name,
            detections=detections,
            evidence=backend.evidence,
        )
        put(self.session, keys.detections(frame.robot_id), message.encode())
