"""Detector settings, from DETECTOR_* environment variables."""

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings
from services.detector.sim_backend import COCO_NAVIGATION_LABELS


class DetectorSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="DETECTOR_", env_nested_delimiter="__")

    robots: str = Field("*", description="robot namespace to serve; '*' serves every robot")
    zenoh: ZenohSettings = ZenohSettings()
    backend: Literal["auto", "sim", "yolo", "centernet"] = Field(
        "auto", description="auto: sim for frames with instance images (rendered worlds), centernet for the rest"
    )
    model_path: Path | None = Field(
        None,
        description="yolo: an Ultralytics YOLOv8/YOLO11 ONNX export; centernet/auto: over the pretrained model",
    )
    names_path: Path | None = Field(None, description="yolo: class names (one per line) instead of the metadata")
    confidence_threshold: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.25, description="yolo: 0.25 unless set; centernet: its metadata's threshold unless set"
    )
    iou_threshold: Annotated[float, Field(gt=0, lt=1)] = 0.45
    input_size_px: Annotated[int, Field(ge=32, le=4096, multiple_of=32)] | None = Field(
        None, description="yolo: the square input size, over the model's own and its metadata's imgsz"
    )
    runtime: Literal["onnxruntime", "opencv-dnn"] = Field(
        "onnxruntime", description="yolo: onnxruntime (CUDA where its GPU build finds a GPU, else CPU) or OpenCV DNN"
    )
    labels: tuple[str, ...] = COCO_NAVIGATION_LABELS
    min_area_px: Annotated[int, Field(ge=1)] = 150
    # The sim backend's noise model (services/detector/sim_backend.py, SimNoise); all 0: exact.
    sim_miss_probability: Annotated[float, Field(ge=0, le=1)] = 0.1
    sim_box_jitter_px: Annotated[float, Field(ge=0)] = 3.0
    sim_mask_jitter_px: Annotated[int, Field(ge=0)] = 2
    sim_label_confusion_probability: Annotated[float, Field(ge=0, le=1)] = 0.03
    sim_false_positives_per_frame: Annotated[float, Field(ge=0)] = 0.05
    sim_seed: int = 0
    frame_queue: Annotated[int, Field(ge=1)] = 4
    max_rate_hz: Annotated[float, Field(gt=0)] | None = Field(
        None,
        description="detect each robot's newest frame at most this often, skipping those between (none: every frame)",
    )

    @model_validator(mode="after")
    def _model_for_yolo(self) -> "DetectorSettings":
        if self.backend == "yolo" and (self.model_path is None or not self.model_path.is_file()):
            raise ValueError(f"the yolo backend needs DETECTOR_MODEL_PATH to name an ONNX file (got {self.model_path})")
        return self
