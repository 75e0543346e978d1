"""`liftnav bench detector` without --model: the detector backends' time per frame side by side
in one run, on the same frames, with the mapper's time per frame on them beside (what a detector
must keep up with): `sim` (the renderer's instance masks) and `centernet` (the pretrained model,
onnxruntime on this machine) on a rendered world's frames, or `centernet` alone on a recording
(`--dataset DIR`: no instance images). The mapper's time is its integration of the frame's depth
and colour into the TSDF and the fused-depth raycast the lifter gets (in-process, no bus). The
first frames warm up and are not counted."""

import json
import time

import numpy as np
from tqdm import tqdm

from liftnav.depth_range import DEPTH_MAX_M
from liftnav.images import decode_rgb, decode_uint16_png
from liftnav_tools.datasets import open_dataset
from liftnav_tools.datasets.extent import depth_extent_m
from liftnav_tools.play import frame_message
from liftnav_tools.sim.cache import rendered_world
from services.detector.backends import load_backend
from services.detector.settings import DetectorSettings
from services.mapper.mapping import Mapper
from services.mapper.settings import MapperSettings
from services.mapper.tsdf import TsdfParams

WARM_UP_FRAMES = 3


def run(args) -> dict:
    if args.dataset:
        dataset, source, backends = open_dataset(args.dataset), str(args.dataset), ["centernet"]
    else:
        path = rendered_world(args.world, width_px=args.width, height_px=args.height)
        dataset, source, backends = open_dataset(path, up_axis="z"), f"world {args.world}", ["sim", "centernet"]
    picks = np.unique(np.linspace(0, len(dataset) - 1, args.frames).astype(int))
    frames = [dataset[int(i)] for i in picks]
    messages = [frame_message(f, "bench", f.frame_id) for f in frames]
    results = {}
    for name in backends:
        backend = load_backend(DetectorSettings(backend=name))
        times_ms, found = [], 0
        for k, message in enumerate(tqdm(messages, desc=f"detecting with {name}", unit="frame")):
            started = time.perf_counter()
            _, detections = backend.detect(message)
            if k >= WARM_UP_FRAMES:
                times_ms.append((time.perf_counter() - started) * 1000)
                found += len(detections)
        results[name] = _row(times_ms, engine=backend.engine, detections_per_frame=found / max(len(times_ms), 1))
    results["mapper"] = _row(_mapper_ms(frames, dataset), engine="open3d tsdf + fused-depth raycast")
    resolution = f"{frames[0].intrinsics.width_px}x{frames[0].intrinsics.height_px}"
    print(f"detector backends and the mapper: {source} ({resolution}), {len(picks)} frames, this machine")
    for name, row in results.items():
        extra = f", {row['detections_per_frame']} detections a frame" if "detections_per_frame" in row else ""
        print(
            f"  {name:10s} {row['engine']:34s} mean {row['ms_mean']} ms ({row['fps']} frames/s), "
            f"p50 {row['ms_p50']} ms, p95 {row['ms_p95']} ms{extra}"
        )
    if args.json:
        print(json.dumps(results))
    return results


def _row(times_ms: list[float], **extra) -> dict:
    mean = float(np.mean(times_ms))
    row = {
        "frames": len(times_ms),
        "ms_mean": round(mean, 1),
        "ms_p50": round(float(np.median(times_ms)), 1),
        "ms_p95": round(float(np.percentile(times_ms, 95)), 1),
        "fps": round(1000.0 / mean, 1),
    }
    for key, value in extra.items():
        row[key] = round(value, 2) if isinstance(value, float) else value
    return row


def _mapper_ms(frames, dataset) -> list[float]:
    """The mapper's per-frame work on these frames: TSDF integration of depth and colour and the
    fused-depth raycast (at the service's stride), as MapperService does for every frame."""
    low, high = depth_extent_m(dataset, DEPTH_MAX_M)
    mapper = Mapper(TsdfParams(block_count=100_000), planning_cell_m=MapperSettings().planning_cell_m,
                    bounds_min_m=low, bounds_max_m=high)  # fmt: skip
    times_ms = []
    for k, frame in enumerate(tqdm(frames, desc="mapping", unit="frame")):
        depth = decode_uint16_png(frame.depth_png)
        camera_matrix = frame.intrinsics.matrix()
        started = time.perf_counter()
        mapper.integrate_frame(
            depth, frame.depth_scale_per_m, camera_matrix, frame.world_from_camera, color_rgb=decode_rgb(frame.color)
        )
        mapper.tsdf.raycast_depth(
            mapper.last_block_keys, camera_matrix, frame.world_from_camera, depth.shape[1], depth.shape[0],
            stride_px=MapperSettings().fused_depth_stride_px,
        )  # fmt: skip
        if k >= WARM_UP_FRAMES:
            times_ms.append((time.perf_counter() - started) * 1000)
    return times_ms


