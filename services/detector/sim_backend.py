"""The `sim` detector backend: a simulated semantic sensor reading the renderer's instance masks.

Every instance whose label is in the prompt list and that shows at least `min_area_px` pixels
becomes a detection with its box and mask; then a seeded noise model makes it imperfect, as a
real detector is: missed detections, box jitter, mask jitter (erosion or dilation), label
confusion and false positives. The noise of frame N depends only on (seed, frame N), so a
stream replays identically whatever was dropped before it.
"""

from dataclasses import dataclass, field

import cv2
import numpy as np

from liftnav.images import decode_uint16_png
from liftnav.messages import RGBDFrame

COCO_NAVIGATION_LABELS = (
    "tv",
    "couch",
    "chair",
    "bed",
    "dining table",
    "potted plant",
    "refrigerator",
    "toilet",
    "sink",
    "oven",
    "microwave",
    "book",
    "clock",
    "vase",
    "laptop",
    "bench",
    "bottle",
    "cup",
    "bowl",
    "person",
)


@dataclass(frozen=True)
class SimDetection:
    label: str
    score: float
    box_xyxy_px: tuple[float, float, float, float]
    mask: np.ndarray  # (H, W) bool


@dataclass(frozen=True)
class SimNoise:
    """The imperfections of the simulated detector; all zero makes it exact."""

    miss_probability: float = 0.1
    box_jitter_px: float = 3.0  # standard deviation of each box edge
    mask_jitter_px: int = 2  # masks eroded or dilated by up to this many pixels
    label_confusion_probability: float = 0.03
    false_positives_per_frame: float = 0.05
    score_range: tuple[float, float] = (0.5, 0.95)
    seed: int = 0


@dataclass(frozen=True)
class SimDetectorParams:
    min_area_px: int = 150
    labels: tuple[str, ...] = COCO_NAVIGATION_LABELS
    noise: SimNoise = field(default_factory=SimNoise)


def exact_detections(
    instance: np.ndarray, instance_labels: dict[int, str], params: SimDetectorParams
) -> list[SimDetection]:
    """instance: (H, W) uint16 ids -> one exact detection per visible, prompted instance."""
    detections = []
    ids, counts = np.unique(instance, return_counts=True)
    for instance_id, area in zip(ids.tolist(), counts.tolist()):
        label = instance_labels.get(instance_id)
        if label not in params.labels or area < params.min_area_px:
            continue
        mask = instance == instance_id
        detections.append(SimDetection(label, 1.0, box_of(mask), mask))
    return detections


def box_of(mask: np.ndarray) -> tuple[float, float, float, float]:
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1)


def _jitter_mask(mask: np.ndarray, pixels: int) -> np.ndarray:
    if pixels == 0:
        return mask
    kernel = np.ones((2 * abs(pixels) + 1,) * 2, np.uint8)
    operation = cv2.dilate if pixels > 0 else cv2.erode
    jittered = operation(mask.astype(np.uint8), kernel).astype(bool)
    return jittered if jittered.any() else mask


def add_noise(
    detections: list[SimDetection], shape: tuple[int, int], noise: SimNoise, labels: tuple[str, ...], frame_id: int
) -> list[SimDetection]:
    """The detections of one frame made imperfect, reproducibly for (noise.seed, frame_id)."""
    rng = np.random.default_rng((noise.seed, frame_id))
    height, width = shape
    noisy = []
    for detection in detections:
        if rng.random() < noise.miss_probability:
            continue
        mask = _jitter_mask(detection.mask, int(rng.integers(-noise.mask_jitter_px, noise.mask_jitter_px + 1)))
        x0, y0, x1, y1 = np.array(box_of(mask)) + rng.normal(0.0, noise.box_jitter_px, 4)
        box = (
            float(np.clip(x0, 0, width - 1)),
            float(np.clip(y0, 0, height - 1)),
            float(np.clip(x1, x0 + 1, width)),
            float(np.clip(y1, y0 + 1, height)),
        )
        label = detection.label
        if rng.random() < noise.label_confusion_probability:
            label = str(rng.choice([other for other in labels if other != label]))
        noisy.append(SimDetection(label, float(rng.uniform(*noise.score_range)), box, mask))
    for _ in range(rng.poisson(noise.false_positives_per_frame)):
        w, h = rng.integers(20, max(21, width // 3)), rng.integers(20, max(21, height // 3))
        x0, y0 = rng.integers(0, width - w), rng.integers(0, height - h)
        mask = np.zeros(shape, bool)
        mask[y0 : y0 + h, x0 : x0 + w] = True
        noisy.append(
            SimDetection(
                str(rng.choice(labels)),
                float(rng.uniform(*noise.score_range)),
                (float(x0), float(y0), float(x0 + w), float(y0 + h)),
                mask,
            )
        )
    return noisy


def detect_instances(
    instance: np.ndarray, instance_labels: dict[int, str], params: SimDetectorParams, *, frame_id: int = 0
) -> list[SimDetection]:
    """The simulated detector: exact detections of the instance image, with params.noise added."""
    exact = exact_detections(instance, instance_labels, params)
    return add_noise(exact, instance.shape, params.noise, params.labels, frame_id)


class SimBackend:
    """The detector backend over the frame's instance image (backends.py)."""

    name, engine, device = "sim", "sim", "CPU"
    evidence = None  # the lifter's own rules were measured on this sensor

    def __init__(self, params: SimDetectorParams) -> None:
        self.params = params

    def for_frame(self, frame: RGBDFrame) -> "SimBackend":
        return self

    def detect(self, frame: RGBDFrame) -> tuple[tuple[int, int], list[SimDetection]]:
        if frame.instance_png is None:
            raise ValueError("the sim backend needs the frame's instance image")
        instance = decode_uint16_png(frame.instance_png)
        return instance.shape, detect_instances(instance, frame.instance_labels, self.params, frame_id=frame.frame_id)


def from_settings(settings) -> SimBackend:
    """From DetectorSettings: its labels, minimum area and sim_* noise."""
    noise = SimNoise(
        miss_probability=settings.sim_miss_probability,
        box_jitter_px=settings.sim_box_jitter_px,
        mask_jitter_px=settings.sim_mask_jitter_px,
        label_confusion_probability=settings.sim_label_confusion_probability,
        false_positives_per_frame=settings.sim_false_positives_per_frame,
        seed=settings.sim_seed,
    )
    return SimBackend(SimDetectorParams(min_area_px=settings.min_area_px, labels=settings.labels, noise=noise))
