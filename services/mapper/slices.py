"""Which z-slices of the published (cropped) planning grid changed since the last publication."""

import numpy as np


class SliceTracker:
    def __init__(self) -> None:
        self._origin_cells: np.ndarray | None = None
        self._last: np.ndarray | None = None

    def changed(self, origin_cells: np.ndarray, crop: np.ndarray) -> tuple[bool, list[int]]:
        """(full, z indices to send): everything when the crop's geometry moved, else changed slices."""
        if self._last is None or self._last.shape != crop.shape or not np.array_equal(origin_cells, self._origin_cells):
            return True, list(range(crop.shape[2]))
        differs = np.any(self._last != crop, axis=(0, 1))
        return False, np.flatnonzero(differs).tolist()

    def commit(self, origin_cells: np.ndarray, crop: np.ndarray) -> None:
        self._origin_cells, self._last = origin_cells.copy(), crop.copy()
