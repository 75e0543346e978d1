"""Detector bus wiring: rgbd frames in, detections out (on the frame's own robot namespace)."""

import logging

import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, Inbox, declare_presence, declare_status, subscribe
from liftnav.images import decode_rgb, decode_uint16_png
from liftnav.masks import crop_mask
from liftnav.messages import Detection, Detections, RGBDFrame
from liftnav.service_runtime import handle_safely
from services.detector.settings import DetectorSettings
from services.detector.sim_backend import SimDetectorParams, SimNoise, detect_instances
from services.detector.yolo_backend import YoloDetector, YoloParams

log = logging.getLogger(__name__)


class DetectorService:
    def __init__(self, settings: DetectorSettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session
        noise = SimNoise(
            miss_probability=settings.sim_miss_probability,
            box_jitter_px=settings.sim_box_jitter_px,
            mask_jitter_px=settings.sim_mask_jitter_px,
            label_confusion_probability=settings.sim_label_confusion_probability,
            false_positives_per_frame=settings.sim_false_positives_per_frame,
            seed=settings.sim_seed,
        )
        self.params = SimDetectorParams(min_area_px=settings.min_area_px, labels=settings.labels, noise=noise)
        self.counters = BusCounters()
        self.inbox = Inbox({"frame": settings.frame_queue})

    def run(self, stop) -> None:
        self.backend = None
        if self.settings.backend == "yolo":  # weights load here, never at import
            self.backend = YoloDetector(
                self.settings.model_path,
                names_path=self.settings.names_path,
                prompt_labels=self.settings.labels,
                params=YoloParams(
                    confidence_threshold=self.settings.confidence_threshold, iou_threshold=self.settings.iou_threshold
                ),
            )
            log.info(
                "yolo model %s (%s, %d classes, input %s)",
                self.settings.model_path,
                self.backend.run.engine,
                len(self.backend.names),
                self.backend.input_hw,
            )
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
        log.info("detector (%s backend) ready for robots %r", self.settings.backend, self.settings.robots)
        try:
            while not stop.is_set():
                item = self.inbox.get(timeout_s=0.1)
                if item is not None:
                    handle_safely(self._on_frame, item[1], what="a frame")
        finally:
            for entity in declared:
                entity.undeclare()

    def status(self) -> dict:
        engine = self.backend.run.engine if self.backend is not None else "sim"
        return {
            "robot_id": self.settings.robots,
            "device": "GPU" if "cuda" in str(engine).lower() else "CPU",
            "backend": self.settings.backend,
            "engine": str(engine),
            "frames_coalesced": self.inbox.dropped["frame"],
            **self.counters.as_dict(),
        }

    def _detect(self, frame: RGBDFrame):
        """(image size (H, W), detections with .label .score .box_xyxy_px .mask); ValueError if unusable."""
        if self.backend is not None:
            image = decode_rgb(frame.color)
            return image.shape[:2], self.backend.detect(image)
        if frame.instance_png is None:
            raise ValueError("the sim backend needs the frame's instance image")
        instance = decode_uint16_png(frame.instance_png)
        return instance.shape, detect_instances(instance, frame.instance_labels, self.params, frame_id=frame.frame_id)

    def _on_frame(self, frame: RGBDFrame) -> None:
        key = keys.rgbd(frame.robot_id)
        try:
            (height, width), found = self._detect(frame)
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
            backend=self.settings.backend,
            detections=detections,
        )
        self.session.put(keys.detections(frame.robot_id), message.encode())
