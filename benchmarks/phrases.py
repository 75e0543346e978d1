"""`liftnav bench phrases`: what people say to name an object, resolved as a goal query is.

Each world is mapped and lifted by the real pipeline (the mapper's TSDF and the lifter on the sim
detector's noisy detections, benchmarks/pipeline.py); the phrases go through the gateway's own
resolution (services/gateway/goals.py: the synonym table, the shipped sentence-embedding model
over the classes seen, qualifiers, planned path lengths answered by the planner's code on the
mapped grid) from where the camera ended. A phrase's expected object comes from ground truth
alone: its class's GT objects, "nearest" / a bare class by the GT shortest path keeping 1.5 r
(benchmarks/mission_gt.py), "largest" by GT box volume, "near the Y" by the GT boxes; it resolves
right when the chosen instance is the one matched one to one (bench lifting's match) to that GT
object. Phrases whose expected object the lifter never lifted are counted apart (a lifting miss,
not a phrase miss). Every miss prints the sentence the REST client would get.
"""

import json
import time
from dataclasses import dataclass

import numpy as np
from fastapi import HTTPException

from benchmarks.lifting import match
from benchmarks.mission_gt import ground_truth
from benchmarks.planner import prepare_world
from liftnav.geometry import point_to_aabb_distance
from liftnav.messages import ObjectInstance, PlanReply, PlanRequest
from liftnav.robot_description import RobotFleet
from services.gateway.class_matcher import ClassMatcher
from services.gateway.goals import _target_object
from services.gateway.schemas import GoalCreate
from services.planner.planning import PlannerParams
from services.planner.replies import answer

WORLDS = ("kitchen", "hall", "procedural:42", "banquet")
ROBOT = "robot1"
SYNONYM = {
    "tv": "go to the telly", "couch": "take me to the sofa", "refrigerator": "go to the fridge",
    "potted plant": "go to the plant", "dining table": "go to the kitchen table", "toilet": "take me to the loo",
    "oven": "go to the stove", "sink": "go to the basin", "laptop": "go to the notebook computer",
    "bed": "go to the bed", "bench": "go to the bench", "clock": "go to the clock", "microwave": "the microwave",
    "chair": "go to a stool", "book": "go to the books", "vase": "go to the vase",
}  # fmt: skip
DESCRIPTION = {
    "bed": "take me to where I sleep", "chair": "take me to somewhere to sit",
    "couch": "somewhere to lie down and relax",
    "tv": "the screen where I watch shows", "refrigerator": "where the cold food is kept",
    "oven": "where I bake bread", "sink": "where I wash the dishes", "toilet": "the bathroom",
    "dining table": "where we eat dinner", "potted plant": "the green leafy thing in a pot", "laptop": "my computer",
    "clock": "what tells the time on the wall", "microwave": "where I heat up leftovers", "bench": "a long wooden seat",
    "book": "something to read", "vase": "the flower holder",
}  # fmt: skip
UNIQUE_BY_M = 0.2  # a qualifier's GT answer counts only when the runner-up is this much further
UNIQUE_BY_VOLUME = 0.2


@dataclass
class Phrase:
    world: str
    text: str
    kind: str  # synonym | description | qualifier
    expected_gt_id: int | None  # None: a 404 is expected
    outcome: str = ""  # right | wrong | refused | unlifted
    answer: str = ""


class MappedWorld:
    """What goals._target_object reads from the gateway's bus: the registry, and plans from the
    planner's own code on the mapped grid."""

    def __init__(self, objects: list[ObjectInstance], grid) -> None:
        self.objects_list, self.grid, self.plan_timeout_s = objects, grid, 2.0
        self.by_id, self.params = {o.id: o for o in objects}, PlannerParams()

    def objects(self, robot_id: str, **_) -> list[ObjectInstance]:
        return self.objects_list

    def plan(self, request: PlanRequest) -> PlanReply:
        started = time.monotonic()
        return answer(request, (1, self.grid), self.by_id, self.params, started_s=started, deadline_s=started + 2.0)


def _gt_path_lengths(paths_m: np.ndarray, gt):
    """obj -> the GT shortest path from the start to a free cell within 0.3 m of the object's box
    (the reachable cells found once, each object's length once)."""
    cells = np.argwhere(np.isfinite(paths_m))
    centres, lengths = gt.centres(cells), paths_m[tuple(cells.T)]
    known: dict[int, float] = {}

    def path_m(obj: dict) -> float:
        if obj["id"] not in known:
            near = point_to_aabb_distance(centres, np.asarray(obj["aabb_min"]), np.asarray(obj["aabb_max"])) <= 0.3
            known[obj["id"]] = float(lengths[near].min()) if near.any() else np.inf
        return known[obj["id"]]

    return path_m


def _volume(obj: dict) -> float:
    return float(np.prod(np.asarray(obj["aabb_max"]) - np.asarray(obj["aabb_min"])))


def _unique(objs: list[dict], key, margin) -> dict | None:
    ranked = sorted(objs, key=key)
    if len(ranked) > 1 and key(ranked[1]) - key(ranked[0]) < margin(ranked[0]):
        return None
    return ranked[0]


def phrase_set(world: str, truth: list[dict], lifted_labels: set[str], path_m) -> list[Phrase]:
    """The world's phrases and the GT object each should reach."""
    phrases = []
    by_label: dict[str, list[dict]] = {}
    for o in truth:
        by_label.setdefault(o["label"], []).append(o)
    for label, objs in sorted(by_label.items()):
        if label not in lifted_labels:
            continue
        nearest = _unique(objs, path_m, lambda _: UNIQUE_BY_M)
        for kind, table in (("synonym", SYNONYM), ("description", DESCRIPTION)):
            if label in table and nearest is not None:
                phrases.append(Phrase(world, table[label], kind, nearest["id"]))
        if len(objs) < 2:
            continue
        if nearest is not None:
            phrases.append(Phrase(world, f"go to the nearest {label}", "qualifier", nearest["id"]))
        farthest = _unique(objs, lambda o: -path_m(o), lambda _: UNIQUE_BY_M)
        if farthest is not None:
            phrases.append(Phrase(world, f"go to the farthest {label}", "qualifier", farthest["id"]))
        largest = _unique(objs, lambda o: -_volume(o), lambda o: UNIQUE_BY_VOLUME * _volume(o))
        if largest is not None:
            phrases.append(Phrase(world, f"go to the largest {label}", "qualifier", largest["id"]))
        for other, refs in sorted(by_label.items()):
            if other == label or other not in lifted_labels or len(refs) != 1:
                continue
            ref = refs[0]

            def to_ref(o, ref=ref):
                gap = point_to_aabb_distance(np.asarray(o["centroid"])[None], np.asarray(ref["aabb_min"]),
                                             np.asarray(ref["aabb_max"]))  # fmt: skip
                return float(gap[0])

            near = _unique(objs, to_ref, lambda _: UNIQUE_BY_M)
            if near is not None:
                phrases.append(Phrase(world, f"go to the {label} next to the {other}", "qualifier", near["id"]))
    phrases.append(Phrase(world, "take me to the moon", "description", None))
    return phrases


def run_world(name: str, matcher: ClassMatcher) -> list[Phrase]:
    world, perception, grid, _, _ = prepare_world(name, lift=True, frames=None)
    instances = perception.registry.instances()
    objects = [i.message() for i in instances]
    truth = perception.truth
    matched = {o["id"]: i.id for i, o in match(instances, truth)}
    start = perception.last_world_from_camera[:3, 3]
    gt = ground_truth(world)
    paths_m = gt.path_m_from(start, 1.5 * RobotFleet().common().radius_m)
    phrases = phrase_set(name, truth, {o.label for o in objects}, _gt_path_lengths(paths_m, gt))
    bus = MappedWorld(objects, grid)
    for phrase in phrases:
        if phrase.expected_gt_id is not None and phrase.expected_gt_id not in matched:
            phrase.outcome, phrase.answer = "unlifted", "its GT object was not lifted"
            continue
        try:
            target, explore_for, resolution = _target_object(bus, matcher, ROBOT, GoalCreate(query=phrase.text), start)
        except HTTPException as exc:
            phrase.answer = f"{exc.status_code}: {exc.detail}"
            phrase.outcome = "right" if phrase.expected_gt_id is None and exc.status_code == 404 else "refused"
            continue
        if target is None:
            phrase.outcome, phrase.answer = "wrong", f"explore for {explore_for}"
            continue
        right = phrase.expected_gt_id is not None and matched[phrase.expected_gt_id] == target.id
        phrase.outcome = "right" if right else "wrong"
        phrase.answer = f"{target.label} #{target.id} ({resolution.by}; {resolution.choice})"
    return phrases



def add_arguments(parser) -> None:
    """`liftnav bench phrases`'s arguments."""
    parser.add_argument("--worlds", help="comma-separated (default: kitchen,hall,procedural:42,banquet)")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    names = [w.strip() for w in args.worlds.split(",") if w.strip()] if args.worlds else list(WORLDS)
    matcher = ClassMatcher(enabled=True)
    phrases = [p for name in names for p in run_world(name, matcher)]
    judged = [p for p in phrases if p.outcome != "unlifted"]
    right = [p for p in judged if p.outcome == "right"]
    for p in phrases:
        mark = {"right": "ok ", "wrong": "XX ", "refused": "XX ", "unlifted": "-- "}[p.outcome]
        print(f"{mark} {p.world:14} {p.kind:11} {p.text!r:48} -> {p.answer}")
    by_kind = {}
    for kind in ("synonym", "description", "qualifier"):
        mine = [p for p in judged if p.kind == kind]
        by_kind[kind] = {"phrases": len(mine), "right": sum(p.outcome == "right" for p in mine)}
    result = {
        "worlds": names,
        "phrases": len(phrases),
        "judged": len(judged),
        "right": len(right),
        "right_pct": round(100.0 * len(right) / max(len(judged), 1), 1),
        "unlifted": len(phrases) - len(judged),
        "by_kind": by_kind,
    }
    print(f"{len(right)} of {len(judged)} phrases resolved to the right instance ({result['right_pct']} %); "
          f"{result['unlifted']} left out (their object was not lifted); by kind: "
          + ", ".join(f"{k} {v['right']}/{v['phrases']}" for k, v in by_kind.items()))  # fmt: skip
    if args.json:
        print(json.dumps(result))
    return result
