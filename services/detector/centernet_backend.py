"""The `centernet` detector backend: LiftNav's pretrained detector, MB3-CenterNet on COCO-80
(models/centernet_mb3_coco.onnx, made at install by scripts/make_detector_model.sh).

    input  [1, 512, 512, 3]  float RGB 0-255, NHWC, the frame resized to it (no letterbox)
    output tower_0/detections [1, 100, 6]: x0, y0, x1, y1 (input pixels), score, class index

Peak picking (CenterNet's 3 x 3 max-pool and top-100) is inside the graph; class-aware NMS after
it is ours (OpenCV's), since neighbouring peaks of one large object both survive. The class names,
the score threshold and the registry's evidence rules for this model are in its ONNX metadata
(`names`, `liftnav_score_threshold`, `liftnav_evidence`); DETECTOR_CONFIDENCE_THRESHOLD, when set,
overrides the threshold. Boxes only: the lifter places a box's object by its central pixels.
"""

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from liftnav.images import decode_rgb
from liftnav.messages import EvidenceRules, RGBDFrame
from liftnav.service_runtime import Unusable
from services.detector.yolo_backend import OnnxRunner, YoloDetection, class_aware_nms, names_from_metadata

log = logging.getLogger(__name__)
OUTPUT = "tower_0/detections"
PRETRAINED_MODEL_PATH = Path(__file__).resolve().parents[2] / "models" / "centernet_mb3_coco.onnx"
MAKE_MODEL = "scripts/make_detector_model.sh (make setup runs it)"


@dataclass(frozen=True)
class CenterNetParams:
    confidence_threshold: float = 0.3
    iou_threshold: float = 0.4


def is_centernet(model_path: Path) -> bool:
    """Whether a file is a CenterNet ONNX export of this layout (its metadata says, else its
    output); False for anything else, a file that is no ONNX model included (its loader says why)."""
    import onnx

    try:
        model = onnx.load(str(model_path), load_external_data=False)
    except Exception:  # protobuf's DecodeError, OSError, ...: not a model this backend reads
        return False
    family = {p.key: p.value for p in model.metadata_props}.get("liftnav_family")
    return family == "centernet" or any(o.name == OUTPUT for o in model.graph.output)


class CenterNetDetector:
    """One model, loaded and run once on a black picture (a model that cannot run is refused here)."""

    def __init__(
        self,
        model_path: Path,
        *,
        prompt_labels: tuple[str, ...] | None = None,
        confidence_threshold: float | None = None,
        runtime: str = "onnxruntime",
    ) -> None:
        self.run = OnnxRunner(model_path, runtime)
        metadata = self.run.metadata  # read by the runtime that loaded it: no second parse, no onnx import
        self.names = names_from_metadata(metadata, model_path)
        self.evidence = None  # the lifter's own rules, for a model whose metadata asks none
        if "liftnav_evidence" in metadata:
            self.evidence = EvidenceRules(**json.loads(metadata["liftnav_evidence"]))
        threshold_source = "DETECTOR_CONFIDENCE_THRESHOLD"
        if confidence_threshold is None:
            confidence_threshold = float(metadata.get("liftnav_score_threshold", CenterNetParams.confidence_threshold))
            threshold_source = "the model's metadata" if "liftnav_score_threshold" in metadata else "the default"
        self.params = CenterNetParams(confidence_threshold=confidence_threshold)
        self.threshold_source = threshold_source
        self.allowed = None if prompt_labels is None else {i for i, n in enumerate(self.names) if n in prompt_labels}
        self.input_hw, self.input_source = (512, 512), "the model's input"
        try:
            self.detect(np.zeros((*self.input_hw, 3), np.uint8))
        except (cv2.error, ValueError, IndexError) as exc:
            raise ValueError(f"{model_path} does not run as a CenterNet model on {self.run.engine}: {exc}") from None

    def detect(self, image_rgb: np.ndarray) -> list[YoloDetection]:
        """Box-only detections in the image's pixels, highest score first."""
        height, width = image_rgb.shape[:2]
        resized = cv2.resize(image_rgb, self.input_hw[::-1], interpolation=cv2.INTER_LINEAR)
        (rows,) = [o for o in self.run(np.ascontiguousarray(resized[None], np.float32)) if o.ndim == 3]
        rows = rows[0]
        if rows.shape[1] != 6:
            raise ValueError(f"the model outputs rows of {rows.shape[1]} values; CenterNet's are 6")
        class_ids = rows[:, 5].astype(int)
        keep = rows[:, 4] >= self.params.confidence_threshold
        if self.allowed is not None:
            keep &= np.isin(class_ids, list(self.allowed))
        rows, class_ids = rows[keep], class_ids[keep]
        scale = np.array([width / self.input_hw[1], height / self.input_hw[0]] * 2)
        boxes = np.clip(rows[:, :4] * scale, 0, [width, height, width, height])
        kept = class_aware_nms(boxes, rows[:, 4], class_ids, self.params.iou_threshold)
        return [
            YoloDetection(self.names[class_ids[k]], float(rows[k, 4]), tuple(float(v) for v in boxes[k]), None)
            for k in kept
            if boxes[k, 2] > boxes[k, 0] and boxes[k, 3] > boxes[k, 1]
        ]


class CenterNetBackend:
    """The detector backend over the frame's colour image (backends.py)."""

    name = "centernet"

    def __init__(self, detector: CenterNetDetector) -> None:
        self.detector = detector
        self.engine = detector.run.engine
        self.device = "GPU" if "cuda" in self.engine.lower() else "CPU"
        self.evidence = detector.evidence

    def for_frame(self, frame: RGBDFrame) -> "CenterNetBackend":
        return self

    def detect(self, frame: RGBDFrame) -> tuple[tuple[int, int], list[YoloDetection]]:
        image = decode_rgb(frame.color)
        return image.shape[:2], self.detector.detect(image)


def open_pretrained(settings) -> CenterNetDetector:
    """The model DETECTOR_MODEL_PATH names, else the pretrained one; Unusable with what to run when
    the file is missing or cannot be loaded."""
    path = settings.model_path or PRETRAINED_MODEL_PATH
    if not path.is_file():
        raise Unusable(f"the pretrained detector {path} is missing; make it with {MAKE_MODEL}")
    explicit = "confidence_threshold" in settings.model_fields_set
    try:
        detector = CenterNetDetector(
            path,
            prompt_labels=settings.labels,
            confidence_threshold=settings.confidence_threshold if explicit else None,
            runtime=settings.runtime,
        )
    except ValueError as exc:
        raise Unusable(str(exc)) from None
    log.warning(
        "centernet model %s (%s): %d COCO classes, detecting %s at score >= %.2f (%s); registry evidence %s",
        path,
        detector.run.engine,
        len(detector.names),
        ", ".join(label for label in settings.labels if label in detector.names),
        detector.params.confidence_threshold,
        detector.threshold_source,
        "from the model's metadata: " + detector.evidence.describe() if detector.evidence else "the lifter's own",
    )
    return detector


def from_settings(settings) -> CenterNetBackend:
    return CenterNetBackend(open_pretrained(settings))
