"""`liftnav detect IMAGE... [--model M]`: a detector checked on pictures before the stack runs it:
the pretrained model (centernet_backend.py) when no model is named, else the ONNX file given (a
CenterNet export of that layout, or an Ultralytics YOLO export). It prints the model's classes,
the labels it keeps, and each detection (label, score, box in image pixels, mask pixels), as text
or JSON, and can draw an overlay (boxes, labels, masks tinted) to look at."""

import json
from pathlib import Path

import cv2
import numpy as np

from services.detector.centernet_backend import MAKE_MODEL, PRETRAINED_MODEL_PATH, CenterNetDetector, is_centernet
from services.detector.yolo_backend import YoloDetection, YoloParams, open_model

OVERLAY_COLOURS_BGR = [(40, 160, 255), (80, 220, 80), (255, 120, 60), (200, 80, 220), (60, 220, 220)]


def read_image_rgb(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"{path} is not an image OpenCV can read")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def overlay(image_rgb: np.ndarray, detections: list[YoloDetection]) -> np.ndarray:
    """BGR picture: each detection's mask tinted, its box and 'label score' drawn."""
    picture = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR)
    for n, detection in enumerate(detections):
        colour = OVERLAY_COLOURS_BGR[n % len(OVERLAY_COLOURS_BGR)]
        if detection.mask is not None:
            picture[detection.mask] = (0.5 * picture[detection.mask] + 0.5 * np.array(colour)).astype(np.uint8)
        x0, y0, x1, y1 = (int(round(v)) for v in detection.box_xyxy_px)
        cv2.rectangle(picture, (x0, y0), (x1, y1), colour, 2)
        cv2.putText(
            picture, f"{detection.label} {detection.score:.2f}", (x0 + 2, max(y0 - 4, 12)),
            cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA,
        )  # fmt: skip
    return picture


def as_dict(detection: YoloDetection) -> dict:
    return {
        "label": detection.label,
        "score": round(detection.score, 4),
        "box_xyxy_px": [round(v, 2) for v in detection.box_xyxy_px],
        "mask_px": None if detection.mask is None else int(detection.mask.sum()),
    }


def open_detector(args, labels: tuple[str, ...] | None):
    """The model --model names (CenterNet or YOLO, by its metadata and outputs), else the pretrained one."""
    path = Path(args.model) if args.model else PRETRAINED_MODEL_PATH
    if not path.is_file():
        made = f"; make it with {MAKE_MODEL}" if not args.model else ""
        raise ValueError(f"the model {path} does not exist{made}")
    if is_centernet(path):
        if args.input_size is not None or args.names:
            raise ValueError(f"{path} is a CenterNet model (input size, names its own): drop --input-size/--names")
        return CenterNetDetector(path, prompt_labels=labels, confidence_threshold=args.conf, runtime=args.runtime)
    if args.input_size is not None and args.input_size % 32:
        raise ValueError(f"--input-size {args.input_size} is not a multiple of 32, the stride YOLO models need")
    return open_model(
        path,
        names_path=Path(args.names) if args.names else None,
        prompt_labels=labels,
        params=YoloParams(confidence_threshold=0.25 if args.conf is None else args.conf),
        input_size_px=args.input_size,
        runtime=args.runtime,
    )


def run(args) -> None:
    labels = tuple(label.strip() for label in args.labels.split(",") if label.strip()) if args.labels else None
    detector = open_detector(args, labels)
    model = str(args.model or PRETRAINED_MODEL_PATH)
    kept = [name for name in detector.names if labels is None or name in labels]
    if not kept:
        raise ValueError(
            f"none of {', '.join(labels)} is a class of {args.model}; its classes: {', '.join(detector.names)}"
        )
    images = [Path(p) for p in args.images]
    out = Path(args.out) if args.out else None
    results = []
    for path in images:
        image = read_image_rgb(path)
        detections = detector.detect(image)
        results.append(
            {"image": str(path), "size_hw": list(image.shape[:2]), "detections": [as_dict(d) for d in detections]}
        )
        if out is not None:
            target = out if len(images) == 1 else out / f"{path.stem}-overlay.png"
            target.parent.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(target), overlay(image, detections)):
                raise ValueError(f"could not write the overlay {target}")
            results[-1]["overlay"] = str(target)
    if args.json:
        print(json.dumps({"model": model, "engine": detector.run.engine, "classes": detector.names,
                          "kept": kept, "input_hw": list(detector.input_hw), "images": results}))  # fmt: skip
        return
    print(f"{model}: {detector.run.engine}, input {detector.input_hw[1]}x{detector.input_hw[0]} "
          f"({detector.input_source}), {len(detector.names)} classes; keeping "
          f"{'every class' if len(kept) == len(detector.names) else ', '.join(kept)}")  # fmt: skip
    for result in results:
        print(
            f"{result['image']}: {len(result['detections'])} detections"
            + (f", overlay {result['overlay']}" if "overlay" in result else "")
        )
        for d in result["detections"]:
            mask = "" if d["mask_px"] is None else f", mask {d['mask_px']} px"
            print(f"  {d['label']:<14} {d['score']:.2f}  box {d['box_xyxy_px']}{mask}")
