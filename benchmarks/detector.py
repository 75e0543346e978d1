"""`liftnav bench detector --model M`: a YOLO export's time per frame on each runtime, side by side
in one run (without --model: the backends and the mapper, detector_backends.py), on a rendered
world's colour frames (the detector service's own YoloDetector: letterbox, inference, decoding,
NMS, masks). The first frames warm up and are not counted."""

import json
import time

import numpy as np
from tqdm import tqdm

from liftnav.images import decode_rgb
from liftnav_tools.argument_types import positive_int
from liftnav_tools.datasets import open_dataset
from liftnav_tools.sim.cache import rendered_world
from services.detector.yolo_backend import RUNTIMES, YoloParams, open_model

WARM_UP_FRAMES = 3



def add_arguments(parser) -> None:
    """`liftnav bench detector`'s arguments."""
    parser.add_argument("--model", default="", help="an Ultralytics ONNX export: its runtimes side by side")
    parser.add_argument("--dataset", default="", help="without --model: a recording's frames (centernet only)")
    parser.add_argument("--runtimes", default="onnxruntime,opencv-dnn")
    parser.add_argument("--world", default="demo", help="whose rendered colour frames are detected")
    parser.add_argument("--frames", type=positive_int, default=30)
    parser.add_argument("--width", type=positive_int, default=640)
    parser.add_argument("--height", type=positive_int, default=480)
    parser.add_argument("--input-size", type=positive_int, default=None, help="square input size, over the model's")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    if not args.model:  # the backends side by side, the mapper beside them
        from benchmarks.detector_backends import run as run_backends

        return run_backends(args)
    runtimes = [r.strip() for r in args.runtimes.split(",") if r.strip()]
    unknown = sorted(set(runtimes) - set(RUNTIMES))
    if unknown:
        raise ValueError(f"unknown runtime(s) {', '.join(unknown)}; choose from {', '.join(RUNTIMES)}")
    dataset = open_dataset(rendered_world(args.world, width_px=args.width, height_px=args.height), up_axis="z")
    images = [decode_rgb(dataset[i].color) for i in np.linspace(0, len(dataset) - 1, args.frames).astype(int)]
    results = {}
    for runtime in runtimes:
        detector = open_model(args.model, params=YoloParams(), input_size_px=args.input_size, runtime=runtime)
        times_ms, found = [], 0
        for k, image in enumerate(tqdm(images, desc=f"detecting on {runtime}", unit="frame")):
            started = time.perf_counter()
            detections = detector.detect(image)
            if k >= WARM_UP_FRAMES:
                times_ms.append((time.perf_counter() - started) * 1000)
                found += len(detections)
        results[runtime] = {
            "engine": detector.run.engine,
            "input": f"{detector.input_hw[1]}x{detector.input_hw[0]} ({detector.input_source})",
            "frames": len(times_ms),
            "ms_mean": round(float(np.mean(times_ms)), 1),
            "ms_p50": round(float(np.median(times_ms)), 1),
            "ms_p95": round(float(np.percentile(times_ms, 95)), 1),
            "detections_per_frame": round(found / max(len(times_ms), 1), 2),
        }
    print(f"detector benchmark: {args.model} on {args.world} ({args.width}x{args.height}), this machine")
    for runtime, row in results.items():
        print(
            f"  {runtime:12s} {row['engine']:16s} input {row['input']}: mean {row['ms_mean']} ms, "
            f"p50 {row['ms_p50']} ms, p95 {row['ms_p95']} ms a frame ({row['frames']} frames, "
            f"{row['detections_per_frame']} detections a frame)"
        )
    if len(results) == 2:
        a, b = (results[r]["ms_mean"] for r in runtimes)
        print(f"  {runtimes[1]} / {runtimes[0]}: {b / a:.2f}x the time")
    if args.json:
        print(json.dumps(results))
    return results
