"""Which instance of a class a goal phrase means: "chair #3"; "the chair near the
table" (the one whose centroid is nearest a table's box); "the largest couch" (box volume);
"the nearest / farthest chair" (by the planned path's length from the robot, the straight line
to the box where the planner could not plan, said so); a bare class goes to the nearest reachable
instance, the others listed in the reply. A qualifier that cannot decide (two within TIE_M, or
volumes within TIE_VOLUME) is Undecided: the gateway answers 409 with the candidates."""

from dataclasses import dataclass

import numpy as np

from liftnav.messages import ObjectInstance
from services.gateway.phrases import GoalPhrase

TIE_M = 0.1  # two distances closer than this cannot tell "nearest" apart
TIE_VOLUME = 0.1  # nor volumes within 10 % "largest"


@dataclass(frozen=True)
class RouteLength:
    metres: float
    planned: bool  # False: the straight line to the box (the planner could not plan it)
    reachable: bool  # False: the planner found no path (goal_unreachable)


@dataclass(frozen=True)
class Choice:
    instance: ObjectInstance
    how: str  # a sentence: how this instance was chosen
    others: list[ObjectInstance]


class Undecided(Exception):
    def __init__(self, message: str, candidates: list[ObjectInstance]) -> None:
        super().__init__(message)
        self.candidates = candidates


class NoSuchInstance(LookupError):
    """The phrase names an instance or a reference the registry does not hold; the message says so."""


def box_distance_m(instance: ObjectInstance, point_world_m) -> float:
    lo, hi = np.asarray(instance.aabb_min_world_m), np.asarray(instance.aabb_max_world_m)
    point = np.asarray(point_world_m, float)
    return float(np.linalg.norm(np.maximum(np.maximum(lo - point, point - hi), 0.0)))


def _volume_m3(instance: ObjectInstance) -> float:
    return float(np.prod(np.asarray(instance.aabb_max_world_m) - np.asarray(instance.aabb_min_world_m)))


def _name(o: ObjectInstance) -> str:
    return f"{o.label} #{o.id}"


def _pick(candidates, key, *, tie, what: str, decide: bool):
    """The candidate with the least key; Undecided when the runner-up is within tie and decide."""
    ranked = sorted(candidates, key=key)
    if decide and len(ranked) > 1 and key(ranked[1]) - key(ranked[0]) < tie(ranked[0]):
        close = [o for o in ranked if key(o) - key(ranked[0]) < tie(ranked[0])]
        raise Undecided(
            f"{what} cannot tell {', '.join(_name(o) for o in close)} apart; name one by id "
            f'("{ranked[0].label} #{ranked[0].id}") or by object_id',
            close,
        )
    return ranked[0]


def choose_instance(
    candidates: list[ObjectInstance],
    phrase: GoalPhrase,
    *,
    references: list[ObjectInstance],
    route_lengths,
) -> Choice:
    """candidates: the registry's instances of the phrase's class (at least one); references: the
    instances of its "near" object's class; route_lengths(candidates) -> {id: RouteLength}."""
    label = candidates[0].label
    if phrase.instance_id is not None:
        for o in candidates:
            if o.id == phrase.instance_id:
                return Choice(o, f"{_name(o)}, by its id", [c for c in candidates if c is not o])
        raise NoSuchInstance(
            f"there is no {label} #{phrase.instance_id}; the {label} instances are "
            f"{', '.join(_name(o) for o in candidates)}"
        )
    if phrase.near_text is not None:
        if not references:
            raise NoSuchInstance(f"no {phrase.near_text!r} has been seen to find the {label} near it")

        def to_reference(o):
            return min(box_distance_m(r, o.centroid_world_m) for r in references if r.id != o.id)

        chosen = _pick(
            candidates,
            to_reference,
            tie=lambda _: TIE_M,
            what=f"near the {references[0].label}",
            decide=len(candidates) > 1,
        )
        return Choice(
            chosen,
            f"the {label} nearest the {references[0].label} ({to_reference(chosen):.2f} m from its box)",
            [c for c in candidates if c is not chosen],
        )
    if phrase.qualifier in ("largest", "smallest"):
        sign = -1.0 if phrase.qualifier == "largest" else 1.0
        chosen = _pick(
            candidates,
            lambda o: sign * _volume_m3(o),
            tie=lambda o: TIE_VOLUME * _volume_m3(o),
            what=f"the {phrase.qualifier} {label}",
            decide=True,
        )
        return Choice(
            chosen,
            f"the {phrase.qualifier} of {len(candidates)} {label} instances ({_volume_m3(chosen):.2f} m³ box)",
            [c for c in candidates if c is not chosen],
        )
    if len(candidates) == 1 and phrase.qualifier is None:
        return Choice(candidates[0], f"the only {label}", [])
    lengths = route_lengths(candidates)
    reachable = [o for o in candidates if lengths[o.id].reachable] or candidates
    sign = -1.0 if phrase.qualifier == "farthest" else 1.0
    chosen = _pick(
        reachable,
        lambda o: sign * lengths[o.id].metres,
        tie=lambda _: TIE_M,
        what=f"the {phrase.qualifier} {label}",
        decide=phrase.qualifier is not None,
    )
    length = lengths[chosen.id]
    measure = "planned path" if length.planned else "straight line to its box (the planner could not plan it)"
    adjective = phrase.qualifier or "nearest reachable"
    return Choice(
        chosen,
        f"the {adjective} of {len(candidates)} {label} instances, {length.metres:.2f} m by {measure}",
        [c for c in candidates if c is not chosen],
    )
