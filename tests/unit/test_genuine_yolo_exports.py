"""Genuine Ultralytics 8.4 ONNX exports (tests/fixtures/yolo, made by make_exports.py there):
a raw YOLOv8n-seg at imgsz 320, an nms=True YOLO11n detect ([1, 300, 6]), a YOLO26n-seg
(end-to-end by default, [1, 300, 38]) and a half=True YOLOv8n-seg (fp16, its graph out of
topological order). On both runtimes the detector finds what Ultralytics' own predictor found."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.detector.yolo_backend import RUNTIMES, YoloDetector, YoloParams

FIXTURES = Path(__file__).parents[1] / "fixtures" / "yolo"
EXPECTED = json.loads((FIXTURES / "expected.json").read_text())
IMAGE_RGB = cv2.cvtColor(cv2.imread(str(FIXTURES / "demo-frame.jpg")), cv2.COLOR_BGR2RGB)
ULTRALYTICS_PREDICT = YoloParams(confidence_threshold=0.25, iou_threshold=0.7, max_detections=300)  # its defaults


def iou(a, b) -> float:
    lo, hi = np.maximum(a[:2], b[:2]), np.minimum(a[2:], b[2:])
    inter = float(np.prod(np.clip(hi - lo, 0, None)))
    return inter / (np.prod(a[2:] - a[:2]) + np.prod(b[2:] - b[:2]) - inter)


@pytest.mark.parametrize("runtime", RUNTIMES)
@pytest.mark.parametrize("model", sorted(EXPECTED))
def test_a_genuine_export_finds_what_ultralytics_found(model, runtime):
    expected = EXPECTED[model]
    detector = YoloDetector(FIXTURES / model, params=ULTRALYTICS_PREDICT, runtime=runtime)
    assert detector.input_hw == (320, 320)  # imgsz 320 exports: their static input, not the 640 default
    found = detector.detect(IMAGE_RGB)
    # OpenCV DNN computes an fp16 graph its own way: a score at the threshold may fall either side
    slack = 2 if expected["options"].get("half") and runtime == "opencv-dnn" else 0
    assert len(found) == pytest.approx(len(expected["labels"]), abs=slack)
    unmatched, missed = list(found), 0
    for k, box in enumerate(np.asarray(expected["boxes_xyxy"])):
        label, score = expected["labels"][k], expected["scores"][k]
        same = [d for d in unmatched if d.label == label and abs(d.score - score) < (0.01 if slack else 1e-3)]
        if not same and missed < slack:
            missed += 1
            continue
        assert same, f"Ultralytics' {label} {score:.4f} at {box.round(1)} not found"
        best = max(same, key=lambda d: iou(np.asarray(d.box_xyxy_px), box))
        assert iou(np.asarray(best.box_xyxy_px), box) > 0.99
        if expected["mask_pixels"] is not None:
            assert best.mask.sum() == pytest.approx(expected["mask_pixels"][k], rel=0.05 if slack else 0.02, abs=20)
        unmatched.remove(best)
    assert missed <= slack
