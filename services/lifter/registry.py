"""The object registry: per-label observation points clustered with DBSCAN into instances
whose ids stay stable as clusters grow and re-cluster (paper III-A, "Spatial Consolidation").

Cost per update is bounded: each label keeps at most `max_points_per_label` recent observations.
"""

import collections
from dataclasses import dataclass

import numpy as np
from sklearn.cluster import DBSCAN

from services.lifter.lifting import Observation


@dataclass(frozen=True)
class RegistryParams:
    eps_m: float = 0.5
    min_samples: int = 3
    max_points_per_label: int = 2000
    match_radius_m: float = 0.75


@dataclass
class Instance:
    id: int
    label: str
    centroid_world_m: np.ndarray
    aabb_min_world_m: np.ndarray
    aabb_max_world_m: np.ndarray
    score: float
    observations: int
    first_seen_ns: int
    last_seen_ns: int


def cluster_points(points: np.ndarray, *, eps_m: float, min_samples: int) -> np.ndarray:
    """DBSCAN labels for (N, 3) points; -1 is noise."""
    if len(points) == 0:
        return np.zeros(0, int)
    return DBSCAN(eps=eps_m, min_samples=min_samples).fit_predict(points)


class ObjectRegistry:
    def __init__(self, params: RegistryParams) -> None:
        self.params = params
        self._history: dict[str, collections.deque[Observation]] = {}
        self._instances: dict[int, Instance] = {}
        self._next_id = 1
        self.version = 0

    def instances(self) -> list[Instance]:
        return sorted(self._instances.values(), key=lambda i: i.id)

    def add(self, observations: list[Observation]) -> None:
        touched = set()
        for obs in observations:
            history = self._history.setdefault(obs.label, collections.deque(maxlen=self.params.max_points_per_label))
            history.append(obs)
            touched.add(obs.label)
        for label in touched:
            self._recluster(label)
        if touched:
            self.version += 1

    def _recluster(self, label: str) -> None:
        history = list(self._history[label])
        points = np.array([o.point_world_m for o in history])
        labels = cluster_points(points, eps_m=self.params.eps_m, min_samples=self.params.min_samples)
        clusters = []
        for cluster in sorted(set(labels.tolist()) - {-1}):
            members = [history[i] for i in np.flatnonzero(labels == cluster)]
            clusters.append(
                Instance(
                    id=-1,
                    label=label,
                    centroid_world_m=np.median([m.point_world_m for m in members], axis=0),
                    aabb_min_world_m=np.min([m.aabb_min_world_m for m in members], axis=0),
                    aabb_max_world_m=np.max([m.aabb_max_world_m for m in members], axis=0),
                    score=float(np.mean([m.score for m in members])),
                    observations=len(members),
                    first_seen_ns=min(m.stamp_ns for m in members),
                    last_seen_ns=max(m.stamp_ns for m in members),
                )
            )
        previous = [i for i in self._instances.values() if i.label == label]
        for instance in previous:
            del self._instances[instance.id]
        for cluster, instance_id in zip(clusters, self._match_ids(clusters, previous)):
            cluster.id = instance_id
            self._instances[instance_id] = cluster

    def _match_ids(self, clusters: list[Instance], previous: list[Instance]) -> list[int]:
        """Greedy nearest-centroid matching: a cluster inherits the id of the old instance it
        continues (the largest one when clusters merge); the rest get new ids."""
        pairs = sorted(
            (
                (float(np.linalg.norm(c.centroid_world_m - p.centroid_world_m)), -p.observations, ci, p.id)
                for ci, c in enumerate(clusters)
                for p in previous
            ),
            key=lambda t: (t[0], t[1]),
        )
        ids: list[int | None] = [None] * len(clusters)
        taken = set()
        for distance, _, ci, pid in pairs:
            if distance <= self.params.match_radius_m and ids[ci] is None and pid not in taken:
                ids[ci] = pid
                taken.add(pid)
        for ci in range(len(clusters)):
            if ids[ci] is None:
                ids[ci] = self._next_id
                self._next_id += 1
        return ids
