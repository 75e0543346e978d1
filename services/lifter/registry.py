"""The object registry: per-label observation points clustered with DBSCAN into instances
whose ids stay stable as clusters grow and re-cluster (paper III-A, "Spatial Consolidation").

Objects must earn their place. A cluster is a candidate until it has been seen from `min_views`
distinct camera positions and weighed over `min_looks` frames that should have shown it (negative
evidence, visibility.py): its support is the fraction of those frames whose detections put the
label there (over the last `support_window` of them). A candidate with support >= `min_support`
is confirmed and gets an id; a cluster whose support falls below it is removed, its observations
with it, so the same false positives replayed do not come back: a confirmed object fades
(logged, counted and recorded), a candidate is rejected (counted). Only confirmed objects are
published.

Cost per update is bounded: each label keeps at most `max_points_per_label` recent observations.
"""

import collections
import logging
import time
from dataclasses import dataclass

import numpy as np
import sklearn
from sklearn.cluster import DBSCAN

from liftnav.messages import ObjectInstance
from services.lifter.cut_pieces import join_cut_pieces
from services.lifter.instance_split import cannot_link, split_co_visible
from services.lifter.lifting import CameraView, Observation, percentiles_per_axis
from services.lifter.registry_params import RegistryParams
from services.lifter.visibility import should_see

log = logging.getLogger(__name__)

EXTENT_PERCENTILE = 10
MERGE_OVERLAP = 0.3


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
    views: int = 0  # distinct camera positions it was seen from
    looks: int = 0  # frames that should have shown it, since it formed
    support: float = 1.0  # the fraction of them that did (over the last support_window)
    confirmed: bool = False

    def message(self) -> ObjectInstance:
        """The instance as the lifter publishes it."""
        return ObjectInstance(
            id=self.id,
            label=self.label,
            centroid_world_m=tuple(self.centroid_world_m),
            aabb_min_world_m=tuple(self.aabb_min_world_m),
            aabb_max_world_m=tuple(self.aabb_max_world_m),
            score=self.score,
            observations=self.observations,
            first_seen_ns=self.first_seen_ns,
            last_seen_ns=self.last_seen_ns,
        )


@dataclass(frozen=True)
class Removal:
    """A confirmed object the registry dropped, for the record."""

    instance: Instance
    reason: str
    removed_ns: int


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
    (low,) = percentiles_per_axis(np.array([m.aabb_min_world_m for m in members]), (EXTENT_PERCENTILE,))
    (high,) = percentiles_per_axis(np.array([m.aabb_max_world_m for m in members]), (100 - EXTENT_PERCENTILE,))
    return low, high


def merge_overlapping(groups: list[list[Observation]], min_overlap: float = MERGE_OVERLAP) -> list[list[Observation]]:
    """Merges clusters whose extents overlap by min_overlap of the smaller one: a large object seen
    from opposite sides gives point clusters farther apart than eps whose boxes are the same object;
    never two that frames showed apart (instance_split.cannot_link). The first such pair (in index
    order) merges, then the next is looked for; extents are computed once and again only for a
    merged cluster (a crowded room's dozens of chairs made this the lifter's largest cost)."""
    groups = [list(g) for g in groups]
    extents = [robust_extent(g) for g in groups]
    while (pair := _first_to_merge(groups, extents, min_overlap)) is not None:
        i, j = pair
        groups[i] += groups.pop(j)
        extents.pop(j)
        extents[i] = robust_extent(groups[i])
    return groups


def _first_to_merge(groups, extents, min_overlap: float) -> tuple[int, int] | None:
    if len(groups) < 2:
        return None
    lo, hi = np.array([e[0] for e in extents]), np.array([e[1] for e in extents])
    sides = np.clip(np.minimum(hi[:, None], hi[None]) - np.maximum(lo[:, None], lo[None]), 0, None)
    volume = np.prod(hi - lo, axis=1)
    smaller = np.minimum(volume[:, None], volume[None])
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(smaller > 0, np.prod(sides, axis=2) / smaller, 0.0)
    for i, j in np.argwhere(np.triu(fraction >= min_overlap, k=1)):  # row-major: (i, j) in index order
        if not cannot_link(groups[i], groups[j]):
            return int(i), int(j)
    return None


def distinct_views(members: list[Observation], cell_m: float) -> int:
    """How many camera-position cells the observations were made from (an observation whose camera
    position is unknown, from a registry stored before positions were, counts as its own view)."""
    cameras = np.array([np.full(3, np.nan) if o.camera_world_m is None else o.camera_world_m for o in members])
    known = np.isfinite(cameras).all(axis=1)
    cells = np.floor(cameras[known] / cell_m).astype(np.int64) + 2**20  # within +-2^20 cells of the origin
    keys = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]  # one int a cell: np.unique(axis=0) is slow
    return len(np.unique(keys)) + int(np.count_nonzero(~known))


class ObjectRegistry:
    def __init__(self, params: RegistryParams) -> None:
        self.params = params
        self._history: dict[str, collections.deque[Observation]] = {}
        self._instances: dict[int, Instance] = {}  # confirmed (id > 0) and candidates (id < 0)
        self._members: dict[int, list[Observation]] = {}
        self._next_id = 1
        self._next_candidate_id = -1
        self._waiting: collections.Counter[str] = collections.Counter()
        self._recent_views: collections.deque[CameraView] = collections.deque(maxlen=params.recent_views)
        self.version = 0
        self.unsaved: list[Observation] = []  # observations a store has not written yet
        self.rewrite_labels: set[str] = set()  # labels whose stored history lost observations
        self.removals: list[Removal] = []  # confirmed objects removed since the store last wrote
        self.faded = 0
        self.rejected = 0

    def instances(self) -> list[Instance]:
        """The confirmed objects, by id."""
        return sorted((i for i in self._instances.values() if i.confirmed), key=lambda i: i.id)

    def clusters(self) -> list[Instance]:
        """Confirmed objects and candidates, by id (candidates first, their ids are negative)."""
        return sorted(self._instances.values(), key=lambda i: i.id)

    def history(self, label: str) -> list[Observation]:
        return list(self._history.get(label, ()))

    @property
    def next_id(self) -> int:
        return self._next_id

    @property
    def next_candidate_id(self) -> int:
        return self._next_candidate_id

    def restore(
        self,
        instances: list[Instance],
        observations: list[Observation],
        *,
        next_id: int,
        version: int,
        next_candidate_id: int = -1,
    ) -> None:
        """Puts back a stored registry: its objects and candidates as they were, its observation
        history (re-clustered, so each cluster knows its members again; ids carry over)."""
        self._instances = {i.id: i for i in instances}
        self._history = {}
        for obs in observations:
            self._history.setdefault(obs.label, collections.deque(maxlen=self.params.max_points_per_label)).append(obs)
        self._next_id, self._next_candidate_id, self.version = next_id, next_candidate_id, version
        self._members = {}
        for label in self._history:
            self._recluster(label)
        self._waiting.clear()
        self.unsaved.clear()
        self.rewrite_labels.clear()
        self.removals.clear()

    def add(self, observations: list[Observation], view: CameraView | None = None) -> bool:
        """Adds a frame's observations; with the frame's view, weighs every cluster the view should
        have shown; re-clusters the labels with enough new ones. True when the published objects
        changed."""
        changed = False
        if view is not None:
            self._weigh(observations, view)
            self._recent_views.append(view.downsampled(self.params.recent_view_width_px))
        for obs in observations:
            history = self._history.setdefault(obs.label, collections.deque(maxlen=self.params.max_points_per_label))
            history.append(obs)
            self._waiting[obs.label] += 1
        self.unsaved += observations
        due = [label for label, waiting in self._waiting.items() if waiting >= self._batch(label)]
        changed |= self._recluster_labels(due)
        return self._judge() or changed

    def _batch(self, label: str) -> int:
        """New observations of a label that wait before it is re-clustered: the cost of one grows
        with its history (DBSCAN, splits, merges over up to max_points_per_label points)."""
        history = self._history.get(label)
        return max(self.params.recluster_batch, int(self.params.recluster_share * (len(history) if history else 0)))

    def flush(self) -> bool:
        """Re-clusters every label with observations waiting (e.g. at the end of a stream)."""
        changed = self._recluster_labels([label for label, waiting in self._waiting.items() if waiting])
        return self._judge() or changed

    def _weigh(self, observations: list[Observation], view: CameraView) -> None:
        """One frame's evidence for every cluster it showed (or should have): a look, and a hit
        when one of its detections of the cluster's label lies in the cluster's box."""
        clusters = list(self._instances.values())
        if not clusters:
            return
        shown = should_see(
            np.array([c.aabb_min_world_m for c in clusters]),
            np.array([c.aabb_max_world_m for c in clusters]),
            view,
            self.params.visibility,
        )
        hits = np.zeros(len(clusters), bool)
        if observations:  # a detection of the cluster's label in its box, grown by eps
            points = np.array([o.point_world_m for o in observations])
            low = np.array([c.aabb_min_world_m for c in clusters])[:, None] - self.params.eps_m
            high = np.array([c.aabb_max_world_m for c in clusters])[:, None] + self.params.eps_m
            inside = np.all((points[None] >= low) & (points[None] <= high), axis=2)
            same_label = np.array([c.label for c in clusters])[:, None] == np.array([o.label for o in observations])
            hits = np.any(inside & same_label, axis=1)
        for cluster, expected, hit in zip(clusters, shown, hits):
            if expected or hit:
                self._look(cluster, bool(hit))

    def _look(self, cluster: Instance, hit: bool) -> None:
        cluster.looks += 1
        cluster.support += (float(hit) - cluster.support) / min(cluster.looks, self.params.support_window)

    def _weigh_past(self, cluster: Instance, members: list[Observation]) -> None:
        """A new cluster's evidence from the kept frames since its first sighting: a hit where one
        of its observations came from, a look where the frame should have shown it."""
        hits = {o.stamp_ns for o in members}
        past = [v for v in self._recent_views if v.stamp_ns >= cluster.first_seen_ns]
        for view in past:
            hit = view.stamp_ns in hits
            if hit or should_see(cluster.aabb_min_world_m, cluster.aabb_max_world_m, view, self.params.visibility)[0]:
                self._look(cluster, hit)

    def _judge(self) -> bool:
        """Confirms the candidates that earned it and removes the clusters that lost support.
        True when the confirmed objects changed."""
        changed = False
        for cluster in list(self._instances.values()):
            if cluster.looks < self.params.min_looks:
                continue
            if cluster.support < self.params.min_support:
                self._remove(cluster)
                changed |= cluster.confirmed
            elif not cluster.confirmed and cluster.views >= self.params.min_views:
                self._confirm(cluster)
                changed = True
        if changed:
            self.version += 1
        return changed

    def _confirm(self, cluster: Instance) -> None:
        del self._instances[cluster.id]
        members = self._members.pop(cluster.id)
        cluster.id, cluster.confirmed = self._next_id, True
        self._next_id += 1
        self._instances[cluster.id], self._members[cluster.id] = cluster, members
        log.debug(
            "object %d (%s) confirmed: %d views, support %.2f",
            cluster.id,
            cluster.label,
            cluster.views,
            cluster.support,
        )

    def _remove(self, cluster: Instance) -> None:
        """Drops a cluster and its observations (from memory now, from the store with its next write)."""
        del self._instances[cluster.id]
        gone = {id(o) for o in self._members.pop(cluster.id)}
        history = self._history[cluster.label]
        kept = [o for o in history if id(o) not in gone]
        history.clear()
        history.extend(kept)
        self.unsaved = [o for o in self.unsaved if id(o) not in gone]
        self.rewrite_labels.add(cluster.label)
        reason = (
            f"detected in {cluster.support:.0%} of the last {min(cluster.looks, self.params.support_window)} frames "
            f"that should have shown it (needs {self.params.min_support:.0%})"
        )
        if not cluster.confirmed:
            self.rejected += 1
            log.debug("candidate %s at %s rejected: %s", cluster.label, np.round(cluster.centroid_world_m, 2), reason)
            return
        self.faded += 1
        self.removals.append(Removal(cluster, reason, time.time_ns()))
        log.info(
            "object %d (%s) at %s faded and was removed: %s",
            cluster.id,
            cluster.label,
            np.round(cluster.centroid_world_m, 2).tolist(),
            reason,
        )

    def _recluster_labels(self, labels: list[str]) -> bool:
        changed = False
        for label in labels:
            changed |= self._recluster(label)
            self._waiting[label] = 0
        if changed:
            self.version += 1
        return changed

    def _recluster(self, label: str) -> bool:
        """Re-clusters one label; True when its confirmed objects changed (moved, grew, went)."""
        history = list(self._history[label])
        points = np.array([o.point_world_m for o in history]).reshape(-1, 3)
        labels = cluster_points(points, eps_m=self.params.eps_m, min_samples=self.params.min_samples)
        groups = [[history[i] for i in np.flatnonzero(labels == c)] for c in sorted(set(labels.tolist()) - {-1})]
        parts = [part for group in groups for part in split_co_visible(group, min_members=self.params.min_samples)]
        groups = join_cut_pieces(merge_overlapping(parts), gap_m=self.params.eps_m)
        clusters = [self._instance_of(label, members) for members in groups]
        previous = [i for i in self._instances.values() if i.label == label]
        for instance in previous:
            del self._instances[instance.id]
            self._members.pop(instance.id, None)
        by_id = {p.id: p for p in previous}
        for cluster, members, instance_id in zip(clusters, groups, self._match_ids(clusters, previous)):
            cluster.id = instance_id
            if instance_id in by_id:  # a cluster goes on with the evidence weighed for it
                before = by_id[instance_id]
                cluster.looks, cluster.support, cluster.confirmed = before.looks, before.support, before.confirmed
            else:
                self._weigh_past(cluster, members)
            self._instances[instance_id], self._members[instance_id] = cluster, members
        return any(p.confirmed for p in previous) or any(c.confirmed for c in clusters)

    def _instance_of(self, label: str, members: list[Observation]) -> Instance:
        low, high = robust_extent(members)
        return Instance(
            id=0,
            label=label,
            centroid_world_m=(low + high) / 2,
            aabb_min_world_m=low,
            aabb_max_world_m=high,
            score=float(np.mean([m.score for m in members])),
            observations=len(members),
            first_seen_ns=min(m.stamp_ns for m in members),
            last_seen_ns=max(m.stamp_ns for m in members),
            views=distinct_views(members, self.params.view_cell_m),
        )

    def _match_ids(self, clusters: list[Instance], previous: list[Instance]) -> list[int]:
        """Greedy nearest-centroid matching: a cluster inherits the id of the old instance it
        continues (a confirmed one before a candidate, the largest one when clusters merge); the
        rest are new candidates."""
        pairs = sorted(
            (
                (
                    not p.confirmed,
                    float(np.linalg.norm(c.centroid_world_m - p.centroid_world_m)),
                    -p.observations,
                    ci,
                    p.id,
                )
                for ci, c in enumerate(clusters)
                for p in previous
            ),
            key=lambda t: t[:3],
        )
        ids: list[int | None] = [None] * len(clusters)
        taken = set()
        for _, distance, _, ci, pid in pairs:
            if distance <= self.params.match_radius_m and ids[ci] is None and pid not in taken:
                ids[ci] = pid
                taken.add(pid)
        for ci in range(len(clusters)):
            if ids[ci] is None:
                ids[ci] = self._next_candidate_id
                self._next_candidate_id -= 1
        return ids
