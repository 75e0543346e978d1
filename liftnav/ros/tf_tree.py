"""A tf tree from /tf and /tf_static: target_from_source at a stamp, composed along the tree, each
moving edge interpolated between the samples around the stamp (translation linear, rotation slerp)."""

import bisect
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


@dataclass
class _Edge:
    parent: str
    static: bool = False
    stamps_ns: list[int] = field(default_factory=list)
    matrices: list[np.ndarray] = field(default_factory=list)

    def at(self, stamp_ns: int, tolerance_ns: int, child: str) -> np.ndarray:
        if self.static:
            return self.matrices[-1]
        k = bisect.bisect_left(self.stamps_ns, stamp_ns)
        if k < len(self.stamps_ns) and self.stamps_ns[k] == stamp_ns:
            return self.matrices[k]
        if 0 < k < len(self.stamps_ns):
            t0, t1 = self.stamps_ns[k - 1], self.stamps_ns[k]
            s = (stamp_ns - t0) / (t1 - t0)
            a, b = self.matrices[k - 1], self.matrices[k]
            out = np.eye(4)
            out[:3, :3] = Slerp([0.0, 1.0], Rotation.from_matrix([a[:3, :3], b[:3, :3]]))(s).as_matrix()
            out[:3, 3] = (1 - s) * a[:3, 3] + s * b[:3, 3]
            return out
        nearest = 0 if k == 0 else len(self.stamps_ns) - 1
        if abs(self.stamps_ns[nearest] - stamp_ns) <= tolerance_ns:
            return self.matrices[nearest]
        raise LookupError(
            f"{self.parent} -> {child} is known from {self.stamps_ns[0] / 1e9:.3f} to "
            f"{self.stamps_ns[-1] / 1e9:.3f} s, not at {stamp_ns / 1e9:.3f} s"
        )


class TfTree:
    def __init__(self) -> None:
        self._edges: dict[str, _Edge] = {}

    def add(self, parent: str, child: str, stamp_ns: int, parent_from_child: np.ndarray, *, static: bool) -> None:
        parent, child = parent.lstrip("/"), child.lstrip("/")
        edge = self._edges.get(child)
        if edge is None or edge.parent != parent:  # a re-parented frame starts over
            edge = self._edges[child] = _Edge(parent, static)
        if static:
            edge.static, edge.stamps_ns, edge.matrices = True, [stamp_ns], [parent_from_child]
            return
        k = bisect.bisect_left(edge.stamps_ns, stamp_ns)
        if k < len(edge.stamps_ns) and edge.stamps_ns[k] == stamp_ns:
            edge.matrices[k] = parent_from_child
        else:
            edge.stamps_ns.insert(k, stamp_ns)
            edge.matrices.insert(k, parent_from_child)

    def prune(self, before_ns: int) -> None:
        """Drops moving edges' samples older than before_ns, keeping each edge's newest two."""
        for edge in self._edges.values():
            if edge.static:
                continue
            k = min(bisect.bisect_left(edge.stamps_ns, before_ns), max(len(edge.stamps_ns) - 2, 0))
            if k > 0:
                del edge.stamps_ns[:k], edge.matrices[:k]

    def frames(self) -> set[str]:
        return set(self._edges) | {e.parent for e in self._edges.values()}

    def _to_root(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self._edges and len(chain) <= len(self._edges) + 1:
            chain.append(self._edges[chain[-1]].parent)
        return chain

    def _root_from(self, chain: list[str], stamp_ns: int, tolerance_ns: int) -> np.ndarray:
        matrix = np.eye(4)
        for child in reversed(chain[:-1]):
            matrix = matrix @ self._edges[child].at(stamp_ns, tolerance_ns, child)
        return matrix

    def lookup(self, target: str, source: str, stamp_ns: int, tolerance_ns: int = 50_000_000) -> np.ndarray:
        """target_from_source at stamp_ns; LookupError with a sentence when they are not connected
        or an edge between them has no sample near the stamp."""
        target, source = target.lstrip("/"), source.lstrip("/")
        up_from_source, up_from_target = self._to_root(source), self._to_root(target)
        common = next((frame for frame in up_from_source if frame in up_from_target), None)
        if common is None:
            known = ", ".join(sorted(self.frames())) or "none"
            raise LookupError(f"no tf path from {source!r} to {target!r}; the frames known are: {known}")
        source_chain = up_from_source[: up_from_source.index(common) + 1]
        target_chain = up_from_target[: up_from_target.index(common) + 1]
        common_from_source = self._root_from(source_chain, stamp_ns, tolerance_ns)
        common_from_target = self._root_from(target_chain, stamp_ns, tolerance_ns)
        return np.linalg.inv(common_from_target) @ common_from_source
