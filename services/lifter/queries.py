"""Registry queries: `?label=tv;near=x,y,z;radius_m=2` (every filter optional)."""

from dataclasses import dataclass

import numpy as np

from services.lifter.registry import Instance


@dataclass(frozen=True)
class ObjectQuery:
    label: str | None = None
    near_world_m: np.ndarray | None = None
    radius_m: float | None = None

    @classmethod
    def parse(cls, get) -> "ObjectQuery":
        """From selector parameters (get(name) -> str | None); ValueError with a sentence."""
        near, radius = get("near"), get("radius_m")
        near_m = None
        if near:
            try:
                near_m = np.array([float(v) for v in near.split(",")])
            except ValueError:
                near_m = np.zeros(0)
            if near_m.shape != (3,) or not np.all(np.isfinite(near_m)):
                raise ValueError(f"near={near!r} must be three finite numbers x,y,z in metres")
        radius_m = None
        if radius:
            try:
                radius_m = float(radius)
            except ValueError:
                radius_m = -1.0
            if not np.isfinite(radius_m) or radius_m <= 0:
                raise ValueError(f"radius_m={radius!r} must be a positive number of metres")
            if near_m is None:
                raise ValueError("radius_m needs near=x,y,z")
        return cls(get("label") or None, near_m, radius_m)

    def select(self, instances: list[Instance]) -> list[Instance]:
        """The matching instances; nearest first when `near` is given."""
        chosen = [i for i in instances if self.label is None or i.label == self.label]
        if self.near_world_m is None:
            return chosen
        distance = {i.id: float(np.linalg.norm(i.centroid_world_m - self.near_world_m)) for i in chosen}
        chosen = [i for i in chosen if self.radius_m is None or distance[i.id] <= self.radius_m]
        return sorted(chosen, key=lambda i: distance[i.id])
