"""`liftnav bench lifting`: worlds' frames through the sim detector (default noise) and the
lifter, judged against each world's ground truth.

Fused depth comes from the mapper's own TSDF code, fused frame by frame as the stream runs (not
counted in the lifting time). Lifting time per frame (the detections lifted and added to the
registry) by the wall clock and as CPU time of the lifting thread (benchmarks/pipeline.py).

A lifted instance matches a GT object of the same label when its centroid lies within 0.3 m of
the object's box; matching is one to one, nearest first.
Precision and recall per world and per class; a merge is an instance whose box holds the centroids
of two or more GT objects of its label (one counted per object beyond the first), a split a GT
object that is the nearest of its label (within the match radius) to two or more instances
(likewise).

`--passes N` replays the stream's lifter inputs (each frame's observations and view) N - 1 more
times into the same registry, as a robot driving the same route again does, and compares the
registry after each pass with the one after the first: the same ids and labels, no phantoms."""

import collections
import dataclasses
import json

import numpy as np

from benchmarks.pipeline import Perception, perceive
from liftnav.geometry import point_to_aabb_distance
from liftnav_tools.argument_types import positive_int
from liftnav_tools.sim.cache import rendered_world
from liftnav_tools.sim.worlds import build_world

MATCH_RADIUS_M = 0.3
CROWDED = ("banquet", "lecture")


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


def _inside(point, lo, hi, grow_m: float = 0.0) -> bool:
    return bool(
        np.all(np.asarray(point) >= np.asarray(lo) - grow_m) and np.all(np.asarray(point) <= np.asarray(hi) + grow_m)
    )


def merges_and_splits(instances, truth: list[dict]) -> tuple[int, int]:
    """(merges, splits) as the module's docstring defines them."""
    merges = 0
    for i in instances:
        held = [
            o for o in truth if o["label"] == i.label and _inside(o["centroid"], i.aabb_min_world_m, i.aabb_max_world_m)
        ]
        merges += max(0, len(held) - 1)
    nearest = collections.Counter()
    for i in instances:
        gaps = [(_gap_m(i, o), o["id"]) for o in truth if o["label"] == i.label]
        if gaps and min(gaps)[0] <= MATCH_RADIUS_M:
            nearest[min(gaps)[1]] += 1
    return merges, sum(max(0, n - 1) for n in nearest.values())


def _gap_m(instance, obj: dict) -> float:
    centroid = np.asarray(instance.centroid_world_m)[None]
    return float(point_to_aabb_distance(centroid, np.asarray(obj["aabb_min"]), np.asarray(obj["aabb_max"]))[0])


def per_class(instances, truth: list[dict], pairs) -> dict[str, dict]:
    """{label: {instances, gt_objects, precision, recall}}."""
    rows = {}
    for label in sorted({o["label"] for o in truth} | {i.label for i in instances}):
        n_instances = sum(i.label == label for i in instances)
        n_truth = sum(o["label"] == label for o in truth)
        matched = sum(i.label == label for i, _ in pairs)
        rows[label] = {
            "instances": n_instances,
            "gt_objects": n_truth,
            "precision": round(matched / n_instances, 3) if n_instances else None,
            "recall": round(matched / n_truth, 3) if n_truth else None,
        }
    return rows



def add_arguments(parser) -> None:
    """`liftnav bench lifting`'s arguments."""
    parser.add_argument("--world", default="demo")
    parser.add_argument(
        "--worlds", help="comma-separated worlds instead of --world, with a table (crowded: banquet,lecture)"
    )
    parser.add_argument("--frames", type=int, default=None, help="frames rendered (default: the world's own)")
    parser.add_argument(
        "--passes", type=positive_int, default=1, help="replay the stream's lifter inputs this many times (default 1)"
    )
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> list[dict]:
    names = [w.strip() for w in args.worlds.split(",") if w.strip()] if args.worlds else [args.world]
    results = [lift_world(name, frames=args.frames, passes=args.passes) for name in names]
    if len(results) > 1:
        print(f"{'world':14} {'inst':>5} {'GT':>4} {'precision':>9} {'recall':>6} {'merges':>6} {'splits':>6} "
              f"{'centroid err m':>14} {'lift ms/frame':>13} {'CPU ms/frame':>12}")  # fmt: skip
        for r in results:
            print(f"{r['world']:14} {r['instances']:5d} {r['gt_objects']:4d} {r['precision']:9.3f} "
                  f"{r['recall']:6.3f} {r['merges']:6d} {r['splits']:6d} {r['centroid_err_median_m']:14.3f} "
                  f"{r['lift_ms_per_frame']:13.2f} {r['lift_cpu_ms_per_frame']:12.2f}")  # fmt: skip
    if args.json:
        print(json.dumps(results if len(results) > 1 else results[0]))
    return results


def lift_world(name: str, *, frames: int | None, passes: int) -> dict:
    world = build_world(name)
    dataset_dir = rendered_world(world, n_frames=frames or world.camera_frames)
    ids_seen = {}
    id_changes = 0

    def track_ids(perception: Perception) -> None:
        nonlocal id_changes
        for instance, obj in match(perception.registry.instances(), perception.truth):
            if obj["id"] in ids_seen and ids_seen[obj["id"]] != instance.id:
                id_changes += 1
            ids_seen[obj["id"]] = instance.id

    perception = perceive(
        dataset_dir,
        bounds_m=world.bounds_m(),
        lift=True,
        on_frame=track_ids,
        label=f"lifting {name}",
    )
    registry, truth, detections_total = perception.registry, perception.truth, perception.detections
    passes = replay(perception, passes)
    instances = registry.instances()
    pairs = match(instances, truth)
    errors = [float(np.linalg.norm(np.asarray(i.centroid_world_m) - o["centroid"])) for i, o in pairs]
    merges, splits = merges_and_splits(instances, truth)
    classes = per_class(instances, truth, pairs)
    result = {
        "world": name,
        "frames": len(perception.lift_ms),
        "detections": detections_total,
        "instances": len(instances),
        "gt_objects": len(truth),
        "precision": round(len(pairs) / max(len(instances), 1), 3),
        "recall": round(len(pairs) / max(len(truth), 1), 3),
        "merges": merges,
        "splits": splits,
        "per_class": classes,
        "centroid_err_median_m": round(float(np.median(errors)) if errors else float("nan"), 3),
        "id_changes": id_changes,
        "lift_ms_per_frame": round(float(np.mean(perception.lift_ms)), 2),
        "lift_cpu_ms_per_frame": round(float(np.mean(perception.lift_cpu_ms)), 2),
        "candidates_rejected": registry.rejected,
        "objects_faded": registry.faded,
        "passes": passes,
    }
    print(f"lifting benchmark: world {name}, {len(perception.lift_ms)} frames, sim detector with its default noise")
    print(
        f"  instances {len(instances)} for {len(truth)} GT objects: precision {result['precision']:.2f}, "
        f"recall {result['recall']:.2f}, merges {merges}, splits {splits}"
    )
    for label, row in classes.items():
        precision, recall = ("-" if row[k] is None else row[k] for k in ("precision", "recall"))
        print(f"    {label:14s} {row['instances']:3d} instances for {row['gt_objects']:3d} GT: precision {precision}, "
              f"recall {recall}")  # fmt: skip
    for instance, obj in pairs:
        print(
            f"    {instance.label:14s} #{instance.id:<3d} {instance.observations:4d} obs from"
            f" {instance.views:3d} views, detected in {instance.support:4.0%} of {instance.looks:4d} looks,"
            " centroid error "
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
        f"lifting {result['lift_ms_per_frame']} ms per frame ({result['lift_cpu_ms_per_frame']} ms CPU); "
        f"candidates rejected {registry.rejected}, "
        f"objects faded {registry.faded}"
    )
    for row in passes:
        print(
            f"  pass {row['pass']:3d}: {row['objects']} objects, {row['phantoms']} phantoms, "
            f"{row['candidates']} candidates; same ids and labels as pass 1: {row['same_as_first']}, "
            f"largest centroid shift {row['max_shift_m']:.3f} m"
        )
    return result


def replay(perception: Perception, passes: int) -> list[dict]:
    """Feeds the recorded lifter inputs passes - 1 more times (stamps moved on by the stream's span
    each time); one row per pass, the first included."""
    registry, truth = perception.registry, perception.truth
    first = {i.id: i for i in registry.instances()}
    stamps = [view.stamp_ns for _, view in perception.lifted_frames]
    span = (max(stamps) - min(stamps) + 1) if stamps else 1
    rows = []
    for n in range(1, passes + 1):
        if n > 1:
            for observations, view in perception.lifted_frames:
                shift = (n - 1) * span
                copies = [dataclasses.replace(o, stamp_ns=o.stamp_ns + shift) for o in observations]
                registry.add(copies, dataclasses.replace(view, stamp_ns=view.stamp_ns + shift))
            registry.flush()
        now = {i.id: i for i in registry.instances()}
        matched = {instance.id for instance, _ in match(now.values(), truth)}
        shared = first.keys() & now.keys()
        rows.append(
            {
                "pass": n,
                "objects": len(now),
                "phantoms": len(now.keys() - matched),
                "candidates": len(registry.clusters()) - len(now),
                "same_as_first": now.keys() == first.keys() and all(now[i].label == first[i].label for i in shared),
                "max_shift_m": round(
                    max(
                        (float(np.linalg.norm(now[i].centroid_world_m - first[i].centroid_world_m)) for i in shared),
                        default=0.0,
                    ),
                    3,
                ),
            }
        )
    return rows
