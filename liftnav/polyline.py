"""Operations on polylines (N, 3) in metres: length, cutting back the ends, resampling."""

import numpy as np


def path_length_m(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0


def arclength_m(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def point_at(points: np.ndarray, s_m: np.ndarray) -> np.ndarray:
    """Points at arclengths s_m (clipped to the polyline)."""
    s = arclength_m(points)
    return np.stack([np.interp(s_m, s, points[:, axis]) for axis in range(3)], axis=-1)


def trim_ends(points: np.ndarray, cut_m: float) -> np.ndarray:
    """The polyline without its first and last cut_m of length (its midpoint if shorter than 2 cut_m)."""
    s = arclength_m(points)
    total = s[-1]
    if total <= 2 * cut_m:
        return point_at(points, np.array([total / 2]))
    inner = s[(s > cut_m) & (s < total - cut_m)]
    return point_at(points, np.concatenate([[cut_m], inner, [total - cut_m]]))


def resample(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """Evenly spaced points at most spacing_m apart, keeping both ends and every corner: each
    segment split into ceil(length / spacing_m) equal steps (at least one), all at once (a loop over
    segments took 50 ms for a floor's trajectory). Repeated points are dropped: a
    trajectory's times must increase, and a zero-length step gives two points one time."""
    points = np.asarray(points, float)
    if len(points) > 1:
        points = points[np.concatenate([[True], np.any(np.diff(points, axis=0) != 0, axis=1)])]
    if len(points) < 2:
        return points[:1].copy()
    steps = np.diff(points, axis=0)
    counts = np.maximum(1, np.ceil(np.linalg.norm(steps, axis=1) / spacing_m).astype(np.int64))
    segment = np.repeat(np.arange(len(steps)), counts)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    fraction = (np.arange(counts.sum()) - first[segment] + 1) / counts[segment]
    return np.concatenate([points[:1], points[segment] + fraction[:, None] * steps[segment]])
