"""Which z-slices of the published (cropped) planning grid changed since the last publication."""

import numpy as np


class SliceTracker:
    def __init__(self) -> None:
        self._origin_cells: np.ndarray | None = None
        self._last: tuple[np.ndarray, ...] | None = None

    def changed(self, origin_cells: np.ndarray, *layers: np.ndarray) -> tuple[bool, list[int]]:
        """(full, z indices to send): everything when the crop's geometry moved, else the z-slices
        in which any layer (states, distances) differs."""
        shape = layers[0].shape
        if self._last is None or self._last[0].shape != shape or not np.array_equal(origin_cells, self._origin_cells):
            return True, list(range(shape[2]))
        differs = np.zeros(shape[2], bool)
        for old, new in zip(self._last, layers):
            differs |= np.any(old != new, axis=(0, 1))
        return False, np.flatnonzero(differs).tolist()

    def commit(self, origin_cells: np.ndarray, *layers: np.ndarray) -> None:
        self._origin_cells, self._last = origin_cells.copy(), tuple(layer.copy() for layer in layers)
