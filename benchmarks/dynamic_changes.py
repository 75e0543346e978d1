"""The registry's reports of a `+changes` world's scripted changes (changes.json), scored:

- each change's **first frame that shows it**: for an object taken away, the first frame from its
  change on whose camera its old place's centre is in view and not hidden (the rendered depth there
  reaches the place); for a move, the first that shows the old place so and the object itself at
  its new place (VISIBLE_PX of its pixels in the instance image): both places;
- the **registry's event** for it: `moved` of the object's label from within MATCH_M of the old
  place, or `missing` (or `removed`) of its label within MATCH_M of the old place; its latency in
  the frames' clock (the event's deciding frame against the first frame that showed it). A move
  reported only as its old place `missing` is reported, but not within its limit;
- **wrong reports**: every `moved`, `missing` or `removed` that matches no scripted change (a
  static object reported changed); the `removed` that says an object is another one, moved, goes
  with that move.
"""

import numpy as np

from liftnav.geometry import invert_rigid, transform_points
from liftnav.images import decode_uint16_png
from liftnav.messages import ObjectChange

MATCH_M = 1.0  # the registry's centre of an object against the box centre of the room's
VISIBLE_PX = 50
LIMITS_S = {"moved": 5.0, "removed": 10.0}  # what the issue asks: moved within 5 s, missing within 10 s


def _place_shown(frame, centre_world_m: np.ndarray, reach_m: float) -> bool:
    """The place's centre projects inside the frame and the depth there reaches it."""
    camera = transform_points(invert_rigid(frame.world_from_camera), centre_world_m[None])[0]
    if camera[2] <= 0.2:
        return False
    k = frame.intrinsics.matrix()
    u, v = int(k[0, 0] * camera[0] / camera[2] + k[0, 2]), int(k[1, 1] * camera[1] / camera[2] + k[1, 2])
    depth_m = decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m
    height, width = depth_m.shape
    if not (0.1 * width <= u < 0.9 * width and 0.1 * height <= v < 0.9 * height):
        return False
    seen = depth_m[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3]
    seen = seen[seen > 0]
    return len(seen) > 0 and float(np.median(seen)) >= camera[2] - reach_m


def first_frame_showing(change: dict, frames) -> int | None:
    lo, hi = (np.asarray(v, float) for v in change["aabb_before"])
    centre, reach_m = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2 + 0.1
    for i in range(change["frame"], len(frames)):
        if not _place_shown(frames[i], centre, reach_m):
            continue
        if change["kind"] == "moved":
            instance = decode_uint16_png(frames[i].instance_png)
            if np.count_nonzero(instance == change["object_id"]) < VISIBLE_PX:
                continue
        return i
    return None


def _matches(change: dict, event: ObjectChange) -> bool:
    if event.label != change["label"]:
        return False
    lo, hi = (np.asarray(v, float) for v in change["aabb_before"])
    old_place = (lo + hi) / 2
    if change["kind"] == "moved":
        if event.kind == "removed" and "moved here" in event.evidence:  # the new place's object, merged
            lo, hi = (np.asarray(v, float) for v in change["aabb_after"])
            return float(np.linalg.norm(np.subtract(event.position_world_m, (lo + hi) / 2))) <= MATCH_M
        if event.kind == "moved":
            return float(np.linalg.norm(np.subtract(event.from_world_m, old_place))) <= MATCH_M
    near = float(np.linalg.norm(np.subtract(event.position_world_m, old_place))) <= MATCH_M
    return event.kind in ("missing", "removed") and near


def score_changes(record: list[dict], events: list[ObjectChange], frames, period_ns: int) -> dict:
    """Per scripted change: the frame that first showed it, the event, its latency; the wrong reports."""
    reports = [e for e in events if e.kind in ("moved", "missing", "removed")]
    explained: set[int] = set()
    scored = []
    for change in record:
        shown = first_frame_showing(change, frames)
        matching = [e for e in reports if _matches(change, e)]
        explained |= {id(e) for e in matching}
        wanted = ("moved",) if change["kind"] == "moved" else ("missing", "removed")
        event = next((e for e in matching if e.kind in wanted and "moved here" not in e.evidence), None)
        if event is None:  # a move seen as its old place empty only: reported, though not as a move
            event = next((e for e in matching if e.kind == "missing"), None)
        latency_s = None if event is None or shown is None else round((event.stamp_ns - shown * period_ns) / 1e9, 2)
        scored.append({
            "kind": change["kind"],
            "label": change["label"],
            "changed_at_frame": change["frame"],
            "first_shown_frame": shown,
            "reported": None if event is None else event.kind,
            "reported_at_frame": None if event is None else int(round(event.stamp_ns / period_ns)),
            "latency_s": latency_s,
            "within_limit": event is not None and event.kind in wanted and latency_s <= LIMITS_S[change["kind"]],
            "evidence": None if event is None else event.evidence,
        })  # fmt: skip
    wrong = [
        {"kind": e.kind, "label": e.label, "object_id": e.object_id, "at_frame": int(round(e.stamp_ns / period_ns)),
         "position_world_m": [round(v, 2) for v in e.position_world_m], "evidence": e.evidence}
        for e in reports if id(e) not in explained
    ]  # fmt: skip
    return {"changes": scored, "wrong_reports": wrong, "appeared": sum(e.kind == "appeared" for e in events)}
