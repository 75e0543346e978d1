"""What the registry tells of the room changing: its decisions (registry.py) as `Change`s, and the
record of them per object (`ChangeLog`, kept in memory and in the registry's file, store.py).

- **missing**: a confirmed object that the last `missing_looks` frames showing its place did not
  detect, over at least `missing_after_s` (the frames' own clock); or sooner, once `empty_looks`
  of those frames see through its place (the fused depth passes most of its probe points: the map
  holds nothing there any more, as the mapper carves a thing taken away). Such a frame shows the
  place (visibility.py): its whole box in the image, near enough, the fused depth not in front of
  it; a detection counts as the object there when its box lies mostly in the object's (a large
  thing moved by less than its size is not still there). Pixels of a person say nothing (the
  lifter blanks their depth), so a passer-by hides an object, never removes it.
- **found**: a missing object detected at its place again.
- **moved**: a missing object of a label that has, since it was last seen, been seen elsewhere (a
  cluster first seen after the missing one's last sighting, that has earned its place or holds it,
  where frames kept from before had seen through its place: it arrived there, it was not just
  first seen; else it is new, and the missing one is removed in time):
  the one at the new place takes the old id, the old place's observations go, and the change says
  from where to where. A goal to the object follows it (services/navigator).
- **removed**: missing for `remove_after_s` more with as many misses again; or a confirmed object
  whose support faded (registry.py); the record keeps why.
- **appeared**: a candidate confirmed (new objects appear as they always have).
"""

import collections
from dataclasses import dataclass

import numpy as np

from liftnav.messages import ObjectChange, ObjectChangeKind

KEPT_PER_OBJECT = 200  # changes kept per object: an object that flickers missing/found cannot grow memory


@dataclass(frozen=True)
class Change:
    kind: ObjectChangeKind
    object_id: int
    label: str
    stamp_ns: int
    position_world_m: np.ndarray
    evidence: str
    from_world_m: np.ndarray | None = None

    def message(self, robot_id: str) -> ObjectChange:
        return ObjectChange(
            robot_id=robot_id,
            object_id=self.object_id,
            label=self.label,
            kind=self.kind,
            stamp_ns=self.stamp_ns,
            position_world_m=tuple(float(v) for v in self.position_world_m),
            from_world_m=None if self.from_world_m is None else tuple(float(v) for v in self.from_world_m),
            evidence=self.evidence,
        )


class ChangeLog:
    """Each object's changes, oldest first (at most KEPT_PER_OBJECT of the newest)."""

    def __init__(self) -> None:
        self._by_object: dict[int, collections.deque[ObjectChange]] = {}

    def add(self, change: ObjectChange) -> None:
        self._by_object.setdefault(change.object_id, collections.deque(maxlen=KEPT_PER_OBJECT)).append(change)

    def of(self, object_id: int) -> list[ObjectChange] | None:
        """The object's changes; None for an id the registry never held."""
        changes = self._by_object.get(object_id)
        return None if changes is None else list(changes)

    def __len__(self) -> int:
        return sum(len(c) for c in self._by_object.values())
