"""The object registry: per-label observation points clustered with DBSCAN into instances
whose ids stay stable as clusters grow and re-cluster (paper III-A, "Spatial Consolidation").

Cost per update is bounded: each label keeps at most `max_points_per_label` recent observations.
"""

import collections
from dataclasses import dataclass

import numpy as np
import sklearn
from sklearn.cluster import DBSCAN

from services.lifter.lifting import Observation

EXTENT_PERCENTILE = 10
MERGE_OVERLAP = 0.3


@dataclass(frozen=True)
class RegistryParams:
    eps_m: float = 0.3
    min_samples: int = 3
    max_points_per_label: int = 2000
    match_radius_m: float = 0.75
    recluster_batch: int = 3  # re-cluster a label once this many new observations wait (bounds the cost)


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
    # The inputs are ours and finite: skip scikit-learn's per-call validation, which costs more
    # than clustering a few hundred points.
    with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
        return DBSCAN(eps=eps_m, min_samples=min_samples).fit_predict(points)


def robust_extent(members: list[Observation]) -> tuple[np.ndarray, np.ndarray]:
    """The extent of a cluster: robust bounds of its views' boxes (10th / 90th percentile, so one
    bad view does not stretch it). Its centre is the instance's centroid: the median of the views'
    points lies on the side the camera saw, up to half an object away from the object's centre."""
    low = np.percentile([m.aabb_min_world_m for m in members], EXTENT_PERCENTILE, axis=0)
    high = np.percentile([m.aabb_max_world_m for m in members], 100 - EXTENT_PERCENTILE, axis=0)
    return low, high


def overlap_fraction(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """Volume of the intersection of two boxes over the smaller box's volume."""
    intersection = np.prod(np.clip(np.minimum(a[1], b[1]) - np.maximum(a[0], b[0]), 0, None))
    smaller = min(np.prod(a[1] - a[0]), np.prod(b[1] - b[0]))
    return float(intersection / smaller) if smaller > 0 else 0.0


def merge_overlapping(groups: list[list[Observation]], min_overlap: float = MERGE_OVERLAP) -> list[list[Observation]]:
    """Merges clusters whose extents overlap by min_overlap of the smaller one: a large object seen
    from opposite sides gives point clusters farther apart than eps whose boxes are the same object."""
    groups = [list(g) for g in groups]
    merged = True
    while merged:
        merged = False
        extents = [robust_extent(g) for g in groups]
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                if overlap_fraction(extents[i], extents[j]) >= min_overlap:
                    groups[i] += groups.pop(j)
                    merged = True
                    break
            if merged:
                break
    return groups


class ObjectRegistry:
    def __init__(self, params: RegistryParams) -> None:
        self.params = params
        self._history: dict[str, collections.deque[Observation]] = {}
        self._instances: dict[int, Instance] = {}
        self._next_id = 1
        self._waiting: collections.Counter[str] = collections.Counter()
        self.version = 0
        self.unsaved: list[Observation] = []  # observations a store has not written yet

    def instances(self) -> list[Instance]:
        return sorted(self._instances.values(), key=lambda i: i.id)

    @property
    def next_id(self) -> int:
        return self._next_id

    def restore(
        self, instances: list[Instance], observations: list[Observation], *, next_id: int, version: int
    ) -> None:
        """Puts back a stored registry: its instances as they were, its observation history."""
        self._instances = {i.id: i for i in instances}
        self._history = {}
        for obs in observations:
            self._history.setdefault(obs.label, collections.deque(maxlen=self.params.max_points_per_label)).append(obs)
        self._next_id, self.version = next_id, version
        self._waiting.clear()
        self.unsaved.clear()

    def add(self, observations: list[Observation]) -> bool:
        """Adds a frame's observations; re-clusters the labels with enough new ones. True when the
        instances changed."""
        for obs in observations:
            history = self._history.setdefault(obs.label, collections.deque(maxlen=self.params.max_points_per_label))
            history.append(obs)
            self._waiting[obs.label] += 1
        self.unsaved += observations
        due = [label for label, waiting in self._waiting.items() if waiting >= self.params.recluster_batch]
        return self._recluster_labels(due)

    def flush(self) -> bool:
        """Re-clusters every label with observations waiting (e.g. at the end of a stream)."""
        return self._recluster_labels([label for label, waiting in self._waiting.items() if waiting])

    def _recluster_labels(self, labels: list[str]) -> bool:
        for label in labels:
            self._recluster(label)
            self._waiting[label] = 0
        if labels:
            self.version += 1
        return bool(labels)

    def _recluster(self, label: str) -> None:
        history = list(self._history[label])
        points = np.array([o.point_world_m for o in history])
        labels = cluster_points(points, eps_m=self.params.eps_m, min_samples=self.params.min_samples)
        groups = [[history[i] for i in np.flatnonzero(labels == c)] for c in sorted(set(labels.tolist()) - {-1})]
        clusters = [self._instance_of(label, members) for members in merge_overlapping(groups)]
        previous = [i for i in self._instances.values() if i.label == label]
        for instance in previous:
            del self._instances[instance.id]
        for cluster, instance_id in zip(clusters, self._match_ids(clusters, previous)):
            cluster.id = instance_id
            self._instances[instance_id] = cluster

    @staticmethod
    def _instance_of(label: str, members: list[Observation]) -> Instance:
        low, high = robust_extent(members)
        return Instance(
            id=-1,
            label=label,
            centroid_world_m=(low + high) / 2,
            aabb_min_world_m=low,
            aabb_max_world_m=high,
            score=float(np.mean([m.score for m in members])),
            observations=len(members),
            first_seen_ns=min(m.stamp_ns for m in members),
            last_seen_ns=max(m.stamp_ns for m in members),
        )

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
