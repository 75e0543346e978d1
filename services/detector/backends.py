"""Detector backends by name (DETECTOR_BACKEND), each a module with a `from_settings` that
builds it: `sim` reads the renderer's instance masks (sim_backend.py), `yolo` runs an Ultralytics
ONNX export (yolo_backend.py), `centernet` the pretrained MB3-CenterNet (centernet_backend.py),
and `auto`, the default, picks `sim` or `centernet` per frame (auto_backend.py). A backend's
module is imported only when it is chosen, so the sim detector never loads a model runtime."""

import importlib
from typing import Protocol

import numpy as np

from liftnav.messages import EvidenceRules, RGBDFrame

MODULES = {
    "auto": "services.detector.auto_backend",
    "sim": "services.detector.sim_backend",
    "yolo": "services.detector.yolo_backend",
    "centernet": "services.detector.centernet_backend",
}


class Found(Protocol):
    label: str
    score: float
    box_xyxy_px: tuple[float, float, float, float]  # in the frame's image
    mask: np.ndarray | None  # (H, W) bool, when the backend segments


class DetectorBackend(Protocol):
    name: str
    engine: str  # what runs it (sim, onnxruntime, opencv-dnn), for the status
    device: str  # CPU or GPU
    evidence: EvidenceRules | None  # the registry's evidence rules its model asks for; None: the lifter's own

    def for_frame(self, frame: RGBDFrame) -> "DetectorBackend":
        """The backend that detects this frame: itself, or the one `auto` picks for it."""

    def detect(self, frame: RGBDFrame) -> tuple[tuple[int, int], list[Found]]:
        """(image size (H, W), detections); ValueError when the frame cannot be used."""


def load_backend(settings) -> DetectorBackend:
    """The backend DetectorSettings.backend names, built from the settings (weights load here)."""
    if settings.backend not in MODULES:
        raise ValueError(f"unknown detector backend {settings.backend!r}; backends: {', '.join(MODULES)}")
    return importlib.import_module(MODULES[settings.backend]).from_settings(settings)
