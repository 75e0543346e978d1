"""The `yolo` detector backend: Ultralytics YOLOv8 / YOLO11 / YOLO26 ONNX exports, detect and seg
heads, raw or end-to-end (`nms=True`, YOLO26's default):

    detect: output0 [1, 4 + C, N]            (cx, cy, w, h in input pixels, then C class scores)
    seg:    output0 [1, 4 + C + 32, N] and   (... then 32 mask coefficients)
            output1 [1, 32, H/4, W/4]         mask prototypes
    end-to-end detect: output0 [1, K, 6]     (x0, y0, x1, y1 in input pixels, score, class id;
    end-to-end seg:    output0 [1, K, 38]     ... then 32 mask coefficients), NMS done by the model

The input size is the model's static one, else the metadata's `imgsz` (DETECTOR_INPUT_SIZE_PX overrides both).

Run with onnxruntime (the default; CUDA when its GPU build finds a GPU) or OpenCV DNN
(DETECTOR_RUNTIME=opencv-dnn). Pre-processing is Ultralytics'
letterbox (aspect kept, grey 114 padding, centred); decoding, class-aware NMS and mask assembly
(sigmoid(coefficients . prototypes), cropped to the box, unletterboxed) are ours; the class-aware
NMS is OpenCV's (cv2.dnn.NMSBoxesBatched). Class names come
from the model's metadata (`names`, as Ultralytics writes it) or a names file; a prompt list keeps
only the classes navigation cares about. No weights are downloaded: the model is a file you give.
"""

import ast
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from liftnav.images import decode_rgb
from liftnav.messages import RGBDFrame
from liftnav.service_runtime import Unusable
from services.detector.onnx_graph import topologically_sorted

log = logging.getLogger(__name__)
MASK_CHANNELS = 32
LETTERBOX_GREY = 114


@dataclass(frozen=True)
class YoloParams:
    confidence_threshold: float = 0.25
    iou_threshold: float = 0.45
    mask_threshold: float = 0.5
    max_detections: int = 100


@dataclass(frozen=True)
class YoloDetection:
    label: str
    score: float
    box_xyxy_px: tuple[float, float, float, float]  # in the original image
    mask: np.ndarray | None  # (H, W) bool of the original image, seg models only


def read_class_names(model_path: Path, names_path: Path | None = None) -> list[str]:
    """Class names by index: from a names file (one per line, or a JSON list/dict), else from the
    ONNX metadata `names` ("{0: 'person', 1: 'bicycle', ...}")."""
    if names_path is not None:
        text = Path(names_path).read_text()
        if text.lstrip().startswith(("[", "{")):
            parsed = json.loads(text)
            return list(parsed) if isinstance(parsed, list) else [parsed[k] for k in sorted(parsed, key=int)]
        return [line.strip() for line in text.splitlines() if line.strip()]
    import onnx

    model = onnx.load(str(model_path), load_external_data=False)
    return names_from_metadata({p.key: p.value for p in model.metadata_props}, model_path)


def names_from_metadata(metadata: dict[str, str], model_path: Path) -> list[str]:
    """Class names by index from a model's metadata `names` ("{0: 'person', 1: 'bicycle', ...}")."""
    if "names" not in metadata:
        raise ValueError(f"{model_path} has no class names in its metadata; give a names file")
    names = ast.literal_eval(metadata["names"])
    return [names[i] for i in sorted(names)] if isinstance(names, dict) else list(names)


def model_input_size(model_path: Path, default: int = 640) -> tuple[tuple[int, int], str]:
    """((height, width) of the model's image input, where it came from): its static dims, else the
    metadata's `imgsz` (Ultralytics writes "[640, 640]" or "640"), else default."""
    import onnx

    model = onnx.load(str(model_path), load_external_data=False)
    height, width = (d.dim_value for d in model.graph.input[0].type.tensor_type.shape.dim[2:4])
    if height and width:
        return (height, width), "the model's input"
    metadata = {p.key: p.value for p in model.metadata_props}
    if "imgsz" in metadata:
        size = ast.literal_eval(metadata["imgsz"])
        size = [size, size] if isinstance(size, int) else list(size)
        return (int(size[0]), int(size[-1])), "the metadata's imgsz"
    return (default, default), f"the default {default} (a dynamic input and no imgsz in the metadata)"


def letterbox(image: np.ndarray, size_hw: tuple[int, int]) -> tuple[np.ndarray, float, tuple[int, int]]:
    """Resized with its aspect kept and padded to size_hw: (image, scale, (pad_left, pad_top))."""
    height, width = image.shape[:2]
    scale = min(size_hw[0] / height, size_hw[1] / width)
    new_h, new_w = round(height * scale), round(width * scale)
    left, top = round((size_hw[1] - new_w) / 2 - 0.1), round((size_hw[0] - new_h) / 2 - 0.1)
    padded = np.full((*size_hw, 3), LETTERBOX_GREY, np.uint8)
    padded[top : top + new_h, left : left + new_w] = cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    return padded, scale, (left, top)


def class_aware_nms(boxes: np.ndarray, scores: np.ndarray, class_ids: np.ndarray, iou_threshold: float) -> np.ndarray:
    """Indices kept by OpenCV's batched NMS (boxes of different classes never suppress each
    other), highest score first; boxes (N, 4) xyxy."""
    if len(boxes) == 0:
        return np.zeros(0, int)
    xywh = np.concatenate([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]], axis=1)
    kept = cv2.dnn.NMSBoxesBatched(xywh.tolist(), scores.tolist(), class_ids.tolist(), 0.0, iou_threshold)
    kept = np.asarray(kept, int).reshape(-1)
    return kept[np.argsort(-scores[kept], kind="stable")]


def decode(predictions: np.ndarray, num_classes: int, params: YoloParams, allowed_classes: np.ndarray | None):
    """[1, 4 + C (+ 32), N] -> (boxes xyxy in input pixels, scores, class ids, mask coefficients or None)."""
    rows = predictions[0].T  # (N, 4 + C (+ 32))
    class_scores = rows[:, 4 : 4 + num_classes]
    class_ids = np.argmax(class_scores, axis=1)
    scores = class_scores[np.arange(len(rows)), class_ids]
    keep = scores >= params.confidence_threshold
    if allowed_classes is not None:
        keep &= np.isin(class_ids, allowed_classes)
    rows, class_ids, scores = rows[keep], class_ids[keep], scores[keep]
    centre, size = rows[:, 0:2], rows[:, 2:4]
    boxes = np.concatenate([centre - size / 2, centre + size / 2], axis=1)
    kept = class_aware_nms(boxes, scores, class_ids, params.iou_threshold)[: params.max_detections]
    coefficients = rows[kept, 4 + num_classes :] if rows.shape[1] > 4 + num_classes else None
    return boxes[kept], scores[kept], class_ids[kept], coefficients


def _end_to_end_rows(predictions: np.ndarray, num_classes: int) -> bool:
    """Whether [1, K, 6 | 38] holds end-to-end rows: scores in [0, 1] and, where a row scores,
    a whole class id of the model's (a raw output of the wrong width would not)."""
    if predictions.shape[2] not in (6, 6 + MASK_CHANNELS):
        return False
    rows = predictions[0]
    scoring = rows[rows[:, 4] > 0]
    ids = scoring[:, 5]
    return bool(
        np.all((rows[:, 4] >= 0) & (rows[:, 4] <= 1))
        and np.all(np.abs(ids - np.round(ids)) < 1e-3)
        and np.all((ids >= 0) & (ids < num_classes))
    )


def decode_end_to_end(predictions: np.ndarray, params: YoloParams, allowed_classes: np.ndarray | None):
    """[1, K, 6 (+ 32)] of an end-to-end export -> as decode(): its rows are already suppressed."""
    rows = predictions[0]
    scores, class_ids = rows[:, 4], rows[:, 5].round().astype(int)
    keep = scores >= params.confidence_threshold
    if allowed_classes is not None:
        keep &= np.isin(class_ids, allowed_classes)
    kept = np.flatnonzero(keep)
    kept = kept[np.argsort(-scores[kept], kind="stable")[: params.max_detections]]
    coefficients = rows[kept, 6:] if rows.shape[1] > 6 else None
    return rows[kept, :4], scores[kept], class_ids[kept], coefficients


def assemble_masks(
    coefficients: np.ndarray,
    prototypes: np.ndarray,
    boxes_input: np.ndarray,
    input_hw: tuple[int, int],
    scale: float,
    pad: tuple[int, int],
    image_hw: tuple[int, int],
    threshold: float,
) -> np.ndarray:
    """(K, H, W) bool masks in the original image from (K, 32) coefficients and (32, h, w) prototypes."""
    channels, proto_h, proto_w = prototypes.shape
    logits = (coefficients @ prototypes.reshape(channels, -1)).reshape(-1, proto_h, proto_w)
    left, top = pad
    new_h, new_w = round(image_hw[0] * scale), round(image_hw[1] * scale)
    cutoff = np.log(threshold / (1 - threshold))  # sigmoid(x) > threshold
    masks = np.zeros((len(logits), *image_hw), bool)
    columns, rows = np.arange(input_hw[1])[None, :], np.arange(input_hw[0])[:, None]
    for k, (logit, box) in enumerate(zip(logits, boxes_input)):
        upsampled = cv2.resize(logit.astype(np.float32), (input_hw[1], input_hw[0]), interpolation=cv2.INTER_LINEAR)
        inside = (columns >= box[0]) & (columns < box[2]) & (rows >= box[1]) & (rows < box[3])
        upsampled = np.where(inside, upsampled, -np.inf)[top : top + new_h, left : left + new_w]
        original = cv2.resize(np.maximum(upsampled, -1e4), (image_hw[1], image_hw[0]), interpolation=cv2.INTER_LINEAR)
        masks[k] = original > cutoff
    return masks


RUNTIMES = ("onnxruntime", "opencv-dnn")


class OnnxRunner:
    """The model on onnxruntime (CUDA where its GPU build and a GPU are there, else CPU) or on
    OpenCV DNN; outputs in the model's order. `engine` names which, e.g. onnxruntime-cpu;
    `metadata` is the model's metadata_props."""

    def __init__(self, model_path: Path, runtime: str = "onnxruntime") -> None:
        if runtime not in RUNTIMES:
            raise ValueError(f"unknown runtime {runtime!r}; choose {' or '.join(RUNTIMES)}")
        self._session = None
        if runtime == "onnxruntime":
            import onnxruntime

            available = onnxruntime.get_available_providers()
            providers = [p for p in ("CUDAExecutionProvider", "CPUExecutionProvider") if p in available]
            try:
                self._session = onnxruntime.InferenceSession(str(model_path), providers=providers)
            except Exception as exc:  # onnxruntime raises its own Fail, InvalidGraph, ...
                raise ValueError(f"onnxruntime cannot load {model_path}: {exc}") from None
            used = self._session.get_providers()[0]
            self.engine = "onnxruntime-cuda" if used == "CUDAExecutionProvider" else "onnxruntime-cpu"
            self.metadata = dict(self._session.get_modelmeta().custom_metadata_map)
            return
        import onnx

        model, moved = topologically_sorted(onnx.load(str(model_path)))
        if moved:
            log.warning(
                "%s lists its nodes out of topological order (as Ultralytics' half=True exports do), which "
                "OpenCV DNN cannot run; running it sorted",
                model_path,
            )
        self.metadata = {p.key: p.value for p in model.metadata_props}
        self._net = cv2.dnn.readNetFromONNX(np.frombuffer(model.SerializeToString(), np.uint8))
        self._outputs = self._net.getUnconnectedOutLayersNames()
        self.engine = "opencv-dnn"

    def __call__(self, blob: np.ndarray) -> list[np.ndarray]:
        if self._session is not None:
            model_input = self._session.get_inputs()[0]
            if model_input.type == "tensor(float16)":  # a half=True export takes fp16
                blob = blob.astype(np.float16)
            return [np.asarray(o, np.float32) for o in self._session.run(None, {model_input.name: blob})]
        self._net.setInput(blob)
        return list(self._net.forward(self._outputs))


class YoloDetector:
    def __init__(
        self,
        model_path: Path,
        *,
        names_path: Path | None = None,
        prompt_labels: tuple[str, ...] | None = None,
        params: YoloParams = YoloParams(),
        input_size_px: int | None = None,
        runtime: str = "onnxruntime",
    ) -> None:
        self.names = read_class_names(model_path, names_path)
        self.input_hw, self.input_source = model_input_size(model_path)
        if input_size_px is not None:
            self.input_hw, self.input_source = (input_size_px, input_size_px), "DETECTOR_INPUT_SIZE_PX"
        self.params = params
        self.allowed_classes = None
        if prompt_labels is not None:
            self.allowed_classes = np.array([i for i, name in enumerate(self.names) if name in prompt_labels], int)
        self.run = OnnxRunner(model_path, runtime)
        try:  # once at load, so that a model that cannot run is refused, not failing every frame
            self.detect(np.full((*self.input_hw, 3), LETTERBOX_GREY, np.uint8))
        except (cv2.error, ValueError) as exc:
            raise ValueError(f"{model_path} does not run on {self.run.engine}: {exc}") from None

    def detect(self, image_rgb: np.ndarray) -> list[YoloDetection]:
        padded, scale, pad = letterbox(image_rgb, self.input_hw)
        blob = np.ascontiguousarray(padded.transpose(2, 0, 1)[None], np.float32) / 255.0
        outputs = self.run(blob)
        predictions = next(o for o in outputs if o.ndim == 3)
        prototypes = next((o for o in outputs if o.ndim == 4), None)
        channels, expected = predictions.shape[1], 4 + len(self.names)
        if channels in (expected, expected + MASK_CHANNELS):
            boxes, scores, class_ids, coefficients = decode(
                predictions, len(self.names), self.params, self.allowed_classes
            )
        elif _end_to_end_rows(predictions, len(self.names)):
            boxes, scores, class_ids, coefficients = decode_end_to_end(predictions, self.params, self.allowed_classes)
        else:
            raise ValueError(
                f"the model outputs {list(predictions.shape)}; {len(self.names)} classes need [1, {expected}, N] "
                f"(detect), [1, {expected + MASK_CHANNELS}, N] (seg), or [1, K, 6] / [1, K, 38] (end-to-end)"
            )
        height, width = image_rgb.shape[:2]
        masks = [None] * len(boxes)
        if coefficients is not None and prototypes is not None and len(boxes):
            masks = assemble_masks(
                coefficients,
                prototypes[0],
                boxes,
                self.input_hw,
                scale,
                pad,
                (height, width),
                self.params.mask_threshold,
            )
        original = (boxes - np.array([pad[0], pad[1], pad[0], pad[1]])) / scale
        original = np.clip(original, 0, [width, height, width, height])
        return [  # a seg detection whose mask is empty has nothing to lift: dropped, as Ultralytics does
            YoloDetection(self.names[c], float(s), tuple(float(v) for v in b), m)
            for b, s, c, m in zip(original, scores, class_ids, masks)
            if m is None or m.any()
        ]


def open_model(model_path: Path, **options) -> YoloDetector:
    """YoloDetector(model_path, **options); ValueError with a sentence when the file is not a
    model it can run (onnx, protobuf and OpenCV each raise their own)."""
    try:
        return YoloDetector(model_path, **options)
    except ValueError:
        raise
    except Exception as exc:
        raise ValueError(f"the yolo model {model_path} cannot be loaded ({type(exc).__name__}: {exc})") from None


class YoloBackend:
    """The detector backend over the frame's colour image (backends.py)."""

    name = "yolo"
    evidence = None  # a user's export: the lifter's own rules (LIFTER_REGISTRY__MIN_SUPPORT, ...)

    def __init__(self, detector: YoloDetector) -> None:
        self.detector = detector
        self.engine = detector.run.engine
        self.device = "GPU" if "cuda" in self.engine.lower() else "CPU"

    def for_frame(self, frame: RGBDFrame) -> "YoloBackend":
        return self

    def detect(self, frame: RGBDFrame) -> tuple[tuple[int, int], list[YoloDetection]]:
        image = decode_rgb(frame.color)
        return image.shape[:2], self.detector.detect(image)


def from_settings(settings) -> YoloBackend:
    """From DetectorSettings: the model, its names, the prompt labels and thresholds; Unusable
    when the model cannot be loaded."""
    try:
        detector = open_model(
            settings.model_path,
            names_path=settings.names_path,
            prompt_labels=settings.labels,
            params=YoloParams(confidence_threshold=settings.confidence_threshold, iou_threshold=settings.iou_threshold),
            input_size_px=settings.input_size_px,
            runtime=settings.runtime,
        )
    except ValueError as exc:
        raise Unusable(str(exc)) from None
    matched = [label for label in settings.labels if label in detector.names]
    if not matched:
        raise Unusable(
            f"none of DETECTOR_LABELS is a class of {settings.model_path}, so it would detect nothing; its classes: "
            f"{_listed(detector.names)}; set DETECTOR_LABELS to those to detect (or DETECTOR_NAMES_PATH)"
        )
    log.warning(
        "yolo model %s (%s, input %dx%d from %s): %d classes: %s; detecting %s%s",
        settings.model_path,
        detector.run.engine,
        detector.input_hw[1],
        detector.input_hw[0],
        detector.input_source,
        len(detector.names),
        _listed(detector.names),
        ", ".join(matched),
        "" if len(matched) == len(settings.labels) else
        f" (not classes of the model: {', '.join(label for label in settings.labels if label not in matched)})",
    )  # fmt: skip
    return YoloBackend(detector)


def _listed(names: list[str], most: int = 12) -> str:
    return ", ".join(names[:most]) + (f", ... ({len(names) - most} more)" if len(names) > most else "")
