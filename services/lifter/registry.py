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

A confirmed object whose place is seen empty goes `missing`, then is `moved` (seen elsewhere) or
`removed`; every such decision is a Change (changes.py says the rules) in `new_changes`.

Cost per update is bounded: each label keeps at most `max_points_per_label` recent observations.
"""

import collections
import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np
import sklearn
from sklearn.cluster import DBSCAN

from liftnav.messages import ObjectInstance
from liftnav.pose_corrections import CorrectionDeltas, moved_box, moved_points
from services.lifter.changes import Change
from services.lifter.cut_pieces import join_cut_pieces
from services.lifter.instance_split import cannot_link, split_co_visible
from services.lifter.lifting import CameraView, Observation, percentiles_per_axis
from services.lifter.registry_params import RegistryParams
from services.lifter.visibility import place_evidence, should_see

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
    missed: int = 0  # confirmed: looks in a row that did not detect it
    missed_since_ns: int = 0  # the first of them
    emptied: int = 0  # of them, the looks whose fused depth passed through its place
    missing_since_ns: int | None = None  # its place was seen empty (changes.py), in this frame

    def carry_evidence(self, before: "Instance") -> None:
        """A re-clustered instance goes on with the evidence weighed for the one it continues."""
        self.looks, self.support, self.confirmed = before.looks, before.support, before.confirmed
        self.missed, self.missed_since_ns, self.missing_since_ns = (
            before.missed,
            before.missed_since_ns,
            before.missing_since_ns,
        )
        self.emptied = before.emptied

    def earned_place(self, params: RegistryParams) -> bool:
        """Seen from enough places, weighed over enough frames, with enough support."""
        return self.views >= params.min_views and self.looks >= params.min_looks and self.support >= params.min_support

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
            state="present" if self.missing_since_ns is None else "missing",
            missing_since_ns=self.missing_since_ns,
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


ARRIVED_VIEWS = 2  # frames that saw through a place before an object was first seen there: it arrived
HELD_MIN_OBSERVATIONS = 10  # an object known from fewer is not held out of re-clustering: its box may be a piece
PRESENT_MARGIN_M = 0.1  # a detection's box within the object's grown by this, at least
PRESENT_SHARE = 0.5  # by this share of its volume, shows the object at its place
SEES_MORE = 2.0  # a detection's box this many times an object's volume sees more of it than is known


def _at_place(observations: list[Observation], low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(clusters, observations) bool: the observation shows the cluster (low, high: (clusters, 1, 3))
    at its place. Its box lies PRESENT_SHARE or more inside the cluster's grown by PRESENT_MARGIN_M:
    stricter than a point in the box grown by eps, a large object moved by less than its size is
    not still at its place. Or it sees more of the object than the cluster knows: its box is
    SEES_MORE times the cluster's or larger and holds PRESENT_SHARE of the cluster's, grown by the
    margin (a table known by its top from close views, then seen whole from across the room: a
    miss streak would hold it, and the whole table would become a second one)."""
    obs_low = np.array([o.aabb_min_world_m for o in observations])[None] - 0.01  # no flat box
    obs_high = np.array([o.aabb_max_world_m for o in observations])[None] + 0.01
    sides = np.minimum(obs_high, high + PRESENT_MARGIN_M) - np.maximum(obs_low, low - PRESENT_MARGIN_M)
    shared = np.prod(np.clip(sides, 0, None), axis=2)
    inside = shared >= PRESENT_SHARE * np.prod(obs_high - obs_low, axis=2)
    cluster_low, cluster_high = low - 0.01, high + 0.01
    around = np.minimum(obs_high + PRESENT_MARGIN_M, cluster_high) - np.maximum(obs_low - PRESENT_MARGIN_M, cluster_low)
    held = np.prod(np.clip(around, 0, None), axis=2)
    cluster_volume = np.prod(cluster_high - cluster_low, axis=2)
    larger = np.prod(obs_high - obs_low, axis=2) >= SEES_MORE * cluster_volume
    return inside | (larger & (held >= PRESENT_SHARE * cluster_volume))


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
        self._before_first_seen: dict[tuple, tuple[bool, bool]] = {}  # _place_before's answers, per cluster as it is
        self.version = 0
        self.unsaved: list[Observation] = []  # observations a store has not written yet
        self.rewrite_labels: set[str] = set()  # labels whose stored history lost observations
        self.removals: list[Removal] = []  # confirmed objects removed since the store last wrote
        self.new_changes: list[Change] = []  # decided since the service last published them
        self._now_ns = 0  # the newest frame weighed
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
    def now_ns(self) -> int:
        """The stamp of the newest frame weighed (0 before one)."""
        return self._now_ns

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
        self.new_changes.clear()

    def add(self, observations: list[Observation], view: CameraView | None = None) -> bool:
        """Adds a frame's observations; with the frame's view, weighs every cluster the view should
        have shown; re-clusters the labels with enough new ones. True when the published objects
        changed."""
        changed = False
        if view is not None:
            self._now_ns = max(self._now_ns, view.stamp_ns)
            changed = self._weigh(observations, view)
            self._recent_views.append(view.downsampled(self.params.recent_view_width_px))
        for obs in observations:
            history = self._history.setdefault(obs.label, collections.deque(maxlen=self.params.max_points_per_label))
            history.append(obs)
            self._waiting[obs.label] += 1
        self.unsaved += observations
        due = [label for label, waiting in self._waiting.items() if waiting >= self._batch(label)]
        changed |= self._recluster_labels(due)
        return self._judge() or changed

    def follow_corrections(self, deltas: CorrectionDeltas) -> int:
        """Moves every observation whose frame a pose correction moved (liftnav.pose_corrections)
        and the frames kept for evidence; each object is formed again from its moved members,
        its id, evidence and state kept. The number of observations moved."""
        moved: dict[int, Observation] = {}
        for label, history in self._history.items():
            kept = []
            for obs in history:
                delta = deltas.at(obs.stamp_ns)
                if delta is not None:
                    low, high = moved_box(delta, obs.aabb_min_world_m, obs.aabb_max_world_m)
                    point = moved_points(delta, obs.point_world_m[None])[0]
                    camera = None if obs.camera_world_m is None else moved_points(delta, obs.camera_world_m[None])[0]
                    moved[id(obs)] = dataclasses.replace(obs, point_world_m=point, aabb_min_world_m=low,
                                                         aabb_max_world_m=high, camera_world_m=camera)  # fmt: skip
                    self.rewrite_labels.add(label)
                kept.append(moved.get(id(obs), obs))
            self._history[label] = collections.deque(kept, maxlen=history.maxlen)
        if not moved:
            return 0
        for instance_id, members in list(self._members.items()):
            self._members[instance_id] = members = [moved.get(id(o), o) for o in members]
            old = self._instances.get(instance_id)
            if old is not None and members:
                fresh = self._instance_of(old.label, members)
                fresh.id = old.id
                fresh.carry_evidence(old)
                self._instances[instance_id] = fresh
        self.unsaved = [moved.get(id(o), o) for o in self.unsaved]
        views = []
        for view in self._recent_views:
            delta = deltas.at(view.stamp_ns)
            pose = view.world_from_camera if delta is None else delta @ view.world_from_camera
            views.append(dataclasses.replace(view, world_from_camera=pose))
        self._recent_views = collections.deque(views, maxlen=self._recent_views.maxlen)
        self._before_first_seen.clear()
        self.version += 1
        return len(moved)

    def _batch(self, label: str) -> int:
        """New observations of a label that wait before it is re-clustered: the cost of one grows
        with its history (DBSCAN, splits, merges over up to max_points_per_label points)."""
        history = self._history.get(label)
        return max(self.params.recluster_batch, int(self.params.recluster_share * (len(history) if history else 0)))

    def flush(self) -> bool:
        """Re-clusters every label with observations waiting (e.g. at the end of a stream)."""
        changed = self._recluster_labels([label for label, waiting in self._waiting.items() if waiting])
        return self._judge() or changed

    def _weigh(self, observations: list[Observation], view: CameraView) -> bool:
        """One frame's evidence for every cluster it showed (or should have): a look, and a hit
        when one of its detections of the cluster's label lies in the cluster's box. True when a
        missing object was found (the published objects changed)."""
        clusters = list(self._instances.values())
        if not clusters:
            return False
        found = len(self.new_changes)
        evidence = place_evidence(
            np.array([c.aabb_min_world_m for c in clusters]),
            np.array([c.aabb_max_world_m for c in clusters]),
            view,
            self.params.visibility,
        )
        hits = present = np.zeros(len(clusters), bool)
        if observations:  # a detection of the cluster's label in its box, grown by eps
            points = np.array([o.point_world_m for o in observations])
            low = np.array([c.aabb_min_world_m for c in clusters])[:, None]
            high = np.array([c.aabb_max_world_m for c in clusters])[:, None]
            eps = self.params.eps_m
            inside = np.all((points[None] >= low - eps) & (points[None] <= high + eps), axis=2)
            same_label = np.array([c.label for c in clusters])[:, None] == np.array([o.label for o in observations])
            hits = np.any(inside & same_label, axis=1)
            present = np.any(_at_place(observations, low, high) & same_label, axis=1)
        for i, (cluster, expected, hit) in enumerate(zip(clusters, evidence.shown, hits)):
            if expected or hit:
                self._look(cluster, bool(hit))
            # its presence: a detection at its place, or a frame that showed it whole (or saw
            # through its place) without one
            if cluster.confirmed and (present[i] or (expected and (evidence.whole[i] or evidence.through[i]))):
                self._follow_presence(cluster, bool(present[i]), bool(evidence.through[i]), view.stamp_ns)
        if len(self.new_changes) > found:  # a missing object found: its published state changed
            self.version += 1
            return True
        return False

    def _look(self, cluster: Instance, hit: bool) -> None:
        cluster.looks += 1
        cluster.support += (float(hit) - cluster.support) / min(cluster.looks, self.params.support_window)

    def _follow_presence(self, cluster: Instance, present: bool, empty: bool, stamp_ns: int) -> None:
        """A confirmed object's streak of frames that showed its place without detecting it there
        (and of those, the ones whose fused depth passed through it)."""
        if not present:
            if cluster.missed == 0:
                cluster.missed_since_ns, cluster.emptied = stamp_ns, 0
            cluster.missed += 1
            cluster.emptied += int(empty)
            return
        cluster.missed, cluster.emptied = 0, 0
        if cluster.missing_since_ns is not None:
            cluster.missing_since_ns = None
            self._change("found", cluster, stamp_ns, "detected at its place again")

    def _change(self, kind: str, cluster: Instance, stamp_ns: int, evidence: str, from_world_m=None) -> None:
        position = cluster.centroid_world_m.copy()
        self.new_changes.append(Change(kind, cluster.id, cluster.label, stamp_ns, position, evidence, from_world_m))
        log.info(
            "object %d (%s) %s at %s: %s",
            cluster.id,
            cluster.label,
            kind,
            np.round(cluster.centroid_world_m, 2).tolist(),
            evidence,
        )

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
        just_missing: dict[int, str] = {}  # id: the evidence (said unless it moved at once)
        for cluster in list(self._instances.values()):
            if cluster.missing_since_ns is not None:
                continue  # a missing object is judged by its absence
            if cluster.confirmed and (evidence := self._went_missing(cluster)):
                just_missing[cluster.id] = evidence
                changed = True
                continue
            if cluster.looks < self.params.min_looks:
                continue
            if cluster.support < self.params.min_support:
                self._remove(cluster)
                changed |= cluster.confirmed
            elif not cluster.confirmed and cluster.earned_place(self.params) and not self._may_have_moved(cluster):
                self._confirm(cluster)
                changed = True
        seen_through = [c for c in self._instances.values()
                        if c.confirmed and c.missing_since_ns is None and c.emptied > 0]  # fmt: skip
        for cluster in seen_through:  # not missing yet, but one of its label has come near: moved
            changed |= self._moved(cluster)
        for cluster in [c for c in self._instances.values() if c.missing_since_ns is not None]:
            if self._moved(cluster):
                changed = True
            elif cluster.id in just_missing:
                self._change("missing", cluster, self._now_ns, just_missing[cluster.id])
            else:
                changed |= self._gone(cluster)
        if changed:
            self.version += 1
        return changed

    def _may_have_moved(self, candidate: Instance) -> bool:
        """A candidate first seen since an object of its label was last seen, while that object's
        place is being seen without it (or was, and it is missing), where it arrived since (_arrived):
        it waits for that object's verdict (moved: it is that object; found or removed: a new one),
        for remove_after_s at most of a streak of misses that never became missing (its place not
        shown again): then it is a new one."""
        return any(
            o.confirmed and o.label == candidate.label and o.missed > 0 and candidate.first_seen_ns > o.last_seen_ns
            and (o.missing_since_ns is not None
                 or (self._now_ns - o.missed_since_ns) / 1e9 <= self.params.remove_after_s)
            and self._came_from(candidate, o)
            for o in self._instances.values()
        )  # fmt: skip

    def _went_missing(self, cluster: Instance) -> str | None:
        """The evidence, when the object's place has now been seen empty long enough."""
        span_s = (self._now_ns - cluster.missed_since_ns) / 1e9
        if cluster.emptied >= self.params.empty_looks:
            cluster.missing_since_ns = self._now_ns
            return (
                f"not detected in the {cluster.missed} frames over {span_s:.1f} s that showed its place, "
                f"and the map sees through it in {cluster.emptied} of them"
            )
        if cluster.missed < self.params.missing_looks or span_s < self.params.missing_after_s:
            return None
        cluster.missing_since_ns = self._now_ns
        return f"not detected in the {cluster.missed} frames over {span_s:.1f} s that showed its place"

    def _moved(self, missing: Instance) -> bool:
        """The missing object (or one whose place frames have seen through since it was last
        detected) is the one of its label seen since, elsewhere (changes.py)."""
        newcomers = [
            c
            for c in self._instances.values()
            if c.label == missing.label
            and c.id != missing.id
            and c.missing_since_ns is None
            and c.first_seen_ns > missing.last_seen_ns
            and (c.confirmed or c.earned_place(self.params))
            and self._came_from(c, missing)
        ]
        if not newcomers:
            return False
        new = min(newcomers, key=lambda c: float(np.linalg.norm(c.centroid_world_m - missing.centroid_world_m)))
        there = "" if self._arrived(new) else ", where no frame had looked before"  # before it takes the old id
        self._drop_observations(missing)
        members = self._members.pop(new.id)
        del self._instances[new.id]
        if new.confirmed:  # it was published as a new object: it is this one
            self._change("removed", new, self._now_ns, f"it is object {missing.id}, moved here")
        new.id, new.confirmed, new.missed = missing.id, True, 0
        self._instances[new.id], self._members[new.id] = new, members
        moved_m = float(np.linalg.norm(new.centroid_world_m - missing.centroid_world_m))
        self._change(
            "moved",
            new,
            self._now_ns,
            f"its place was seen empty and it was seen {moved_m:.2f} m away{there}",
            from_world_m=missing.centroid_world_m.copy(),
        )
        return True

    def _came_from(self, newcomer: Instance, missing: Instance) -> bool:
        """Whether the newcomer may be the missing object, moved: it arrived where frames had seen
        through (_arrived), or it is within moved_unseen_m of it where no frame kept had looked
        before (nothing says it stood there all along; a sink pushed 1 m from the wall)."""
        if self._arrived(newcomer):
            return True
        near_m = float(np.linalg.norm(newcomer.centroid_world_m - missing.centroid_world_m))
        return near_m <= self.params.moved_unseen_m and not self._shown_before(newcomer)

    def _arrived(self, newcomer: Instance) -> bool:
        """Whether frames kept from before the newcomer was first seen saw through its place
        (ARRIVED_VIEWS of them): it came there since. An object first seen where no frame had
        looked before is new to the registry, not moved: the room may always have held it."""
        return self._place_before(newcomer)[0]

    def _shown_before(self, newcomer: Instance) -> bool:
        """Whether a frame kept from before it was first seen showed its place."""
        return self._place_before(newcomer)[1]

    def _place_before(self, newcomer: Instance) -> tuple[bool, bool]:
        """What the frames kept from before the newcomer was first seen said of its place: seen
        through by ARRIVED_VIEWS of them, and shown by any. Weighed once per cluster as it is (its
        id, observations and first sighting): every judgement asks, the frames before do not change."""
        key = (newcomer.id, newcomer.observations, newcomer.first_seen_ns)
        if key not in self._before_first_seen:
            if len(self._before_first_seen) > 10_000:
                self._before_first_seen.clear()
            before = [v for v in self._recent_views if v.stamp_ns < newcomer.first_seen_ns]
            seen_through, shown = 0, False
            for view in before:
                evidence = place_evidence(newcomer.aabb_min_world_m, newcomer.aabb_max_world_m, view,
                                          self.params.visibility)  # fmt: skip
                seen_through += int(evidence.through[0])
                shown |= bool(evidence.shown[0])
            self._before_first_seen[key] = (seen_through >= ARRIVED_VIEWS, shown)
        return self._before_first_seen[key]

    def _gone(self, missing: Instance) -> bool:
        """A missing object nobody saw elsewhere is removed after remove_after_s and as many misses again."""
        missing_s = (self._now_ns - missing.missing_since_ns) / 1e9
        if missing_s < self.params.remove_after_s or missing.missed < 2 * self.params.missing_looks:
            return False
        self._remove(
            missing,
            f"missing for {missing_s:.1f} s: not detected in the {missing.missed} frames that showed its place",
        )
        return True

    def _confirm(self, cluster: Instance) -> None:
        del self._instances[cluster.id]
        members = self._members.pop(cluster.id)
        cluster.id, cluster.confirmed = self._next_id, True
        self._next_id += 1
        self._instances[cluster.id], self._members[cluster.id] = cluster, members
        self._change(
            "appeared",
            cluster,
            self._now_ns,
            f"seen from {cluster.views} places, detected in {cluster.support:.0%} of {cluster.looks} frames",
        )

    def _drop_observations(self, cluster: Instance) -> None:
        """Drops a cluster and its observations (from memory now, from the store with its next write)."""
        del self._instances[cluster.id]
        gone = {id(o) for o in self._members.pop(cluster.id)}
        history = self._history[cluster.label]
        kept = [o for o in history if id(o) not in gone]
        history.clear()
        history.extend(kept)
        self.unsaved = [o for o in self.unsaved if id(o) not in gone]
        self.rewrite_labels.add(cluster.label)

    def _remove(self, cluster: Instance, reason: str | None = None) -> None:
        """Drops a cluster for lost support (or the reason given): a candidate is rejected, a
        confirmed object removed for the record."""
        self._drop_observations(cluster)
        frames = min(cluster.looks, self.params.support_window)
        reason = reason or (
            f"faded: detected in {cluster.support:.0%} of the last {frames} frames that should have shown it "
            f"(needs {self.params.min_support:.0%})"
        )
        if not cluster.confirmed:
            self.rejected += 1
            log.debug("candidate %s at %s rejected: %s", cluster.label, np.round(cluster.centroid_world_m, 2), reason)
            return
        self.faded += 1
        self.removals.append(Removal(cluster, reason, time.time_ns()))
        self._change("removed", cluster, self._now_ns, reason)

    def _recluster_labels(self, labels: list[str]) -> bool:
        changed = False
        for label in labels:
            changed |= self._recluster(label)
            self._waiting[label] = 0
        if changed:
            self.version += 1
        return changed

    def _recluster(self, label: str) -> bool:
        """Re-clusters one label; True when its confirmed objects changed (moved, grew, went).

        An object whose place frames are showing without it (a miss streak, or missing) is held
        as it is: what is seen since, elsewhere, is never clustered into it (a chair moved 1 m
        would otherwise join its old place as a cut piece), but may be it, moved (_moved). Not
        while its box may be a piece of it (_streak_holds): held, it would stay so, the rest of it
        a second object beside it (the demo's couch, until this)."""
        previous = [i for i in self._instances.values() if i.label == label]
        held = [p for p in previous if p.confirmed and (p.missing_since_ns is not None or self._streak_holds(p))]
        for p in held:  # with what was seen of it before its streak and not clustered yet
            members = self._members.setdefault(p.id, [])
            known = {id(o) for o in members}
            low, high = p.aabb_min_world_m - self.params.eps_m, p.aabb_max_world_m + self.params.eps_m
            members += [
                o
                for o in self._history[label]
                if id(o) not in known
                and o.stamp_ns < p.missed_since_ns
                and np.all((o.point_world_m >= low) & (o.point_world_m <= high))
            ]
        held_members = {id(o) for p in held for o in self._members.get(p.id, ())}
        previous = [p for p in previous if p not in held]
        history = [o for o in self._history[label] if id(o) not in held_members]
        points = np.array([o.point_world_m for o in history]).reshape(-1, 3)
        labels = cluster_points(points, eps_m=self.params.eps_m, min_samples=self.params.min_samples)
        groups = [[history[i] for i in np.flatnonzero(labels == c)] for c in sorted(set(labels.tolist()) - {-1})]
        parts = [part for group in groups for part in split_co_visible(group, min_members=self.params.min_samples)]
        groups = join_cut_pieces(merge_overlapping(parts), gap_m=self.params.eps_m)
        clusters = [self._instance_of(label, members) for members in groups]
        for instance in previous:
            del self._instances[instance.id]
            self._members.pop(instance.id, None)
        by_id = {p.id: p for p in previous}
        for cluster, members, instance_id in zip(clusters, groups, self._match_ids(clusters, previous)):
            cluster.id = instance_id
            if instance_id in by_id:  # a cluster goes on with the evidence weighed for it
                cluster.carry_evidence(by_id[instance_id])
            else:
                self._weigh_past(cluster, members)
            self._instances[instance_id], self._members[instance_id] = cluster, members
        return any(p.confirmed for p in previous) or any(c.confirmed for c in clusters)

    @staticmethod
    def _streak_holds(cluster: Instance) -> bool:
        """Whether a miss streak holds a confirmed object out of re-clustering (_recluster): not
        while it is known from fewer than HELD_MIN_OBSERVATIONS (its first few: a couch's end, seen
        first; a detection of the rest of it misses that box, but the rest is near it). (Nor did a
        streak hold one while detections of its label grazed it, near its place and not mostly
        inside it: a sink pushed 1 m from the wall grazes its old place, and joined it.)"""
        return cluster.missed > 0 and cluster.observations >= HELD_MIN_OBSERVATIONS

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
