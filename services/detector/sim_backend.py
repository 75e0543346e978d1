"""The `sim` detector backend: a simulated semantic sensor reading the renderer's instance masks.

Every instance whose label is in the prompt list and that shows at least `min_area_px` pixels
becomes a detection with its exact box and mask. (The noise model of misses, jitter, label
confusion and false positives is issue 4's.)
"""

from dataclasses import dataclass

import numpy as np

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
class SimDetectorParams:
    min_area_px: int = 150
    labels: tuple[str, ...] = COCO_NAVIGATION_LABELS


def detect_instances(
    instance: np.ndarray, instance_labels: dict[int, str], params: SimDetectorParams
) -> list[SimDetection]:
    """instance: (H, W) uint16 ids -> one detection per visible, prompted instance."""
    detections = []
    ids, counts = np.unique(instance, return_counts=True)
    for instance_id, area in zip(ids.tolist(), counts.tolist()):
        label = instance_labels.get(instance_id)
        if label not in params.labels or area < params.min_area_px:
            continue
        mask = instance == instance_id
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        box = (float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1))
        detections.append(SimDetection(label, 1.0, box, mask))
    return detections
