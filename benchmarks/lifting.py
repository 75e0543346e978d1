"""`liftnav bench lifting`: a world's frames through the sim detector (default noise) and the
lifter, judged against the world's ground truth.

Fused depth comes from the mapper's own TSDF code, fused frame by frame as the stream runs (not
counted in the lifting time). A lifted instance matches a GT object of the same label when its
centroid lies within 0.5 m of the object's box; matching is one to one, nearest first."""

import json
import time

import numpy as np
from tqdm import tqdm

from liftnav.datasets import open_dataset
from liftnav.geometry import point_to_aabb_distance
from liftnav.images import decode_uint16_png
from liftnav.sim.cache import rendered_world
from services.detector.sim_backend import SimDetectorParams, detect_instances
from services.lifter.lifting import Observation, lift_pixels
from services.lifter.registry import ObjectRegistry, RegistryParams
from services.mapper.mapping import Mapper
from services.mapper.settings import MapperSettings
from services.mapper.tsdf import TsdfParams

MATCH_RADIUS_M = 0.5
FUSED_DEPTH_STRIDE_PX = MapperSettings.model_fields["fused_depth_stride_px"].default  # as the mapper serves it


def match(instances, truth: list[dict]) -> list[tuple[object, dict]]:
    """One-to-one pairs (instance, GT object) of the same label within MATCH_RADIUS_M, nearest first."""
    candidates = []
    for instance in instances:
        for obj in truth:
            if obj["label"] == instance.label:
                gap = float(
                    point_to_aabb_distance(
                        np.asarray(instance.centroid_world_m)[None],
                        np.asarray(obj["aabb_min"]),
                        np.asarray(obj["aabb_max"]),
                    )[0]
                )
                if gap <= MATCH_RADIUS_M:
                    candidates.append((gap, instance.id, obj["id"], instance, obj))
    pairs, used_instances, used_objects = [], set(), set()
    for _, instance_id, object_id, instance, obj in sorted(candidates, key=lambda c: c[:3]):
        if instance_id not in used_instances and object_id not in used_objects:
            pairs.append((instance, obj))
            used_instances.add(instance_id)
            used_objects.add(object_id)
    return pairs


def run(args) -> dict:
    dataset_dir = rendered_world(args.world, n_frames=args.frames)
    dataset = open_dataset(dataset_dir)
    params = SimDetectorParams()
    truth = [o for o in json.loads((dataset_dir / "objects.json").read_text()) if o["label"] in params.labels]
    size = np.max([o["aabb_max"] for o in truth], axis=0)
    mapper = Mapper(
        TsdfParams(block_count=100_000), planning_cell_m=0.05, bounds_min_m=(-0.5, -0.5, -0.5), bounds_max_m=size + 1.0
    )
    registry = ObjectRegistry(RegistryParams())
    lift_ms, ids_seen, id_changes, detections_total = [], {}, 0, 0
    for frame in tqdm(dataset, desc=f"lifting {args.world}", unit="frame"):
        depth = decode_uint16_png(frame.depth_png)
        camera_matrix = frame.intrinsics.matrix()
        mapper.integrate_frame(
            depth,
            frame.depth_scale_per_m,
            camera_matrix,
            frame.world_from_camera,
            color_rgb=np.zeros((*depth.shape, 3), np.uint8),
        )
        fused = mapper.tsdf.raycast_depth(
            mapper.last_block_keys,
            camera_matrix,
            frame.world_from_camera,
            depth.shape[1],
            depth.shape[0],
            stride_px=FUSED_DEPTH_STRIDE_PX,
        )
        detections = detect_instances(
            decode_uint16_png(frame.instance_png), frame.instance_labels, params, frame_id=frame.frame_id
        )
        detections_total += len(detections)
        started = time.perf_counter()
        observations = []
        for detection in detections:
            lifted = lift_pixels(detection.mask, fused, camera_matrix, frame.world_from_camera)
            if lifted is not None:
                observations.append(Observation(detection.label, detection.score, *lifted, frame.frame_id))
        registry.add(observations)
        lift_ms.append((time.perf_counter() - started) * 1000)
        for instance, obj in match(registry.instances(), truth):
            if obj["id"] in ids_seen and ids_seen[obj["id"]] != instance.id:
                id_changes += 1
            ids_seen[obj["id"]] = instance.id
    registry.flush()
    instances = registry.instances()
    pairs = match(instances, truth)
    errors = [float(np.linalg.norm(np.asarray(i.centroid_world_m) - o["centroid"])) for i, o in pairs]
    result = {
        "world": args.world,
        "frames": len(dataset),
        "detections": detections_total,
        "instances": len(instances),
        "gt_objects": len(truth),
        "precision": round(len(pairs) / max(len(instances), 1), 3),
        "recall": round(len(pairs) / max(len(truth), 1), 3),
        "centroid_err_median_m": round(float(np.median(errors)) if errors else float("nan"), 3),
        "id_changes": id_changes,
        "lift_ms_per_frame": round(float(np.mean(lift_ms)), 2),
    }
    print(f"lifting benchmark: world {args.world}, {len(dataset)} frames, sim detector with its default noise")
    print(
        f"  instances {len(instances)} for {len(truth)} GT objects: precision {result['precision']:.2f}, "
        f"recall {result['recall']:.2f}"
    )
    for instance, obj in pairs:
        print(
            f"    {instance.label:14s} #{instance.id:<3d} {instance.observations:4d} obs, centroid error "
            f"{np.linalg.norm(np.asarray(instance.centroid_world_m) - obj['centroid']):.3f} m"
        )
    for instance in instances:
        if all(instance is not i for i, _ in pairs):
            print(
                f"    unmatched: {instance.label} #{instance.id} at {np.round(instance.centroid_world_m, 2).tolist()}"
                f" ({instance.observations} obs)"
            )
    print(
        f"  median centroid error {result['centroid_err_median_m']} m; id changes {id_changes}; "
        f"lifting {result['lift_ms_per_frame']} ms per frame"
    )
    if args.json:
        print(json.dumps(result))
    return result
