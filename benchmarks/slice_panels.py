"""Benchmark pictures of map slices side by side: each slice (an (nx, ny, 3) BGR image indexed by
cell) drawn north up, scaled, titled, and the panels written as one row."""

from pathlib import Path

import cv2
import numpy as np


def slice_panel(image_xy: np.ndarray, title: str, scale: int) -> np.ndarray:
    """The slice with +y up, each cell `scale` pixels, the title in its corner."""
    panel = cv2.resize(np.flipud(image_xy.transpose(1, 0, 2)), None, fx=scale, fy=scale,
                       interpolation=cv2.INTER_NEAREST)  # fmt: skip
    cv2.putText(panel, title, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return panel


def write_row(panels: list[np.ndarray], out_path: Path) -> None:
    """The panels side by side, 8 white pixels between, as one picture."""
    height = max(p.shape[0] for p in panels)
    row = np.hstack([np.pad(p, ((0, height - p.shape[0]), (0, 8), (0, 0)), constant_values=255) for p in panels])
    out_path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out_path), row)
