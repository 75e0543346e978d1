"""A registry scored against a user's reference objects: per class, the lifted instances matched
one to one to reference objects of their label, nearest first, within a match radius (the
object's own `match_radius_m`, else the file's, else 0.5 m); precision = matched instances /
instances of the class, recall = matched references / references of the class; centroid errors of
the matches. Classes the registry holds that the reference does not list are reported apart
(a reference need not list every book), never counted as false.

A reference file (JSON): {"match_radius_m": 0.5, "objects": [{"label": "tv", "centroid_m": [x, y, z]}, ...]}
or the bare list, centroids in the recording's own frame, metres."""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DEFAULT_MATCH_RADIUS_M = 0.5


@dataclass(frozen=True)
class ReferenceObject:
    label: str
    centroid_m: np.ndarray  # (3,) in the frame the scoring is done in
    match_radius_m: float


def read_reference(path: Path, lifted_from_recording: np.ndarray) -> list[ReferenceObject]:
    """The file's objects with their centroids turned into LiftNav's frame (4 x 4)."""
    try:
        data = json.loads(Path(path).read_text())
        objects = data["objects"] if isinstance(data, dict) else data
        radius = float(data.get("match_radius_m", DEFAULT_MATCH_RADIUS_M)) if isinstance(data, dict) else 0.5
        references = []
        for o in objects:
            centroid = np.asarray(o["centroid_m"], float)
            if centroid.shape != (3,) or not np.all(np.isfinite(centroid)):
                raise ValueError(f"{o['label']}: centroid_m must be three finite numbers")
            turned = lifted_from_recording[:3, :3] @ centroid + lifted_from_recording[:3, 3]
            references.append(ReferenceObject(str(o["label"]), turned, float(o.get("match_radius_m", radius))))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(
            f"{path} is not a reference LiftNav reads ({exc}); expected JSON "
            '{"objects": [{"label": "tv", "centroid_m": [x, y, z]}, ...]} in the recording\'s frame'
        ) from None
    if not references:
        raise ValueError(f"{path} lists no reference objects")
    return references


def score(instances, references: list[ReferenceObject]) -> dict:
    """{"classes": {label: {...}}, "unreferenced": {label: count}, "matches": [...]}; instances
    have label and centroid_world_m."""
    classes, matches = {}, []
    for label in sorted({r.label for r in references}):
        refs = [r for r in references if r.label == label]
        found = [i for i in instances if i.label == label]
        pairs = sorted(
            (float(np.linalg.norm(np.asarray(i.centroid_world_m) - r.centroid_m)), n, k)
            for n, i in enumerate(found)
            for k, r in enumerate(refs)
        )
        used_found, used_refs, errors = set(), set(), []
        for distance, n, k in pairs:
            if n in used_found or k in used_refs or distance > refs[k].match_radius_m:
                continue
            used_found.add(n)
            used_refs.add(k)
            errors.append(distance)
            matches.append({"label": label, "instance_id": found[n].id, "reference": k, "error_m": round(distance, 3)})
        classes[label] = {
            "instances": len(found),
            "references": len(refs),
            "matched": len(errors),
            "precision": round(len(errors) / len(found), 3) if found else None,
            "recall": round(len(errors) / len(refs), 3),
            "centroid_errors_m": [round(e, 3) for e in sorted(errors)],
        }
    unreferenced = {}
    for instance in instances:
        if instance.label not in classes:
            unreferenced[instance.label] = unreferenced.get(instance.label, 0) + 1
    matched = sum(c["matched"] for c in classes.values())
    total_found = sum(c["instances"] for c in classes.values())
    totals = {
        "precision": round(matched / total_found, 3) if total_found else None,
        "recall": round(matched / len(references), 3),
        "median_centroid_error_m": round(float(np.median([m["error_m"] for m in matches])), 3) if matches else None,
    }
    return {"classes": classes, "unreferenced": unreferenced, "matches": matches, "totals": totals}
