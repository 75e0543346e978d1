"""Colour registered to depth when a recording did not do it and states no colour calibration
(7-Scenes' raw Kinect images): the colour camera seen from the depth camera as a scale about the
image centre and a shift, measured on the recording's own edges. Depth discontinuities and colour
edges are the same object outlines; the scale and shift that bring the depth edges of a few frames
closest to the colour edges (mean distance, capped) are found by a coarse grid and two finer ones.

A scale and shift leave out the parallax between the two cameras (a Kinect's 2.5 cm baseline:
about 8 px between 1 m and 2.5 m away), which is why the fit does not reach zero."""

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

EDGE_LOG_DEPTH = 0.05  # a depth discontinuity: 5 % from one pixel to the next
CAP_PX = 10.0  # a depth edge farther than this from any colour edge counts this much (clutter, no match)


@dataclass(frozen=True)
class ColorRegistration:
    """colour pixel = scale * (depth pixel - centre) + centre + shift."""

    scale: float
    shift_px: tuple[float, float]
    centre_px: tuple[float, float]
    edge_distance_px: float  # mean (capped) distance of depth edges to colour edges, after
    unregistered_distance_px: float  # the same, taking the two images as registered

    def colour_in_depth_camera(self, color_bgr: np.ndarray, shape_hw: tuple[int, int]) -> np.ndarray:
        """The colour image resampled at the depth image's pixels."""
        (cx, cy), (tx, ty), s = self.centre_px, self.shift_px, self.scale
        depth_to_colour = np.array([[s, 0, cx - s * cx + tx], [0, s, cy - s * cy + ty]], np.float64)
        return cv2.warpAffine(
            color_bgr, depth_to_colour, (shape_hw[1], shape_hw[0]), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_REPLICATE,
        )  # fmt: skip

    def describe(self) -> str:
        return (
            f"colour = {self.scale:.3f} x depth pixel about the centre, shifted ({self.shift_px[0]:+.1f}, "
            f"{self.shift_px[1]:+.1f}) px (mean edge distance {self.unregistered_distance_px:.1f} -> "
            f"{self.edge_distance_px:.1f} px)"
        )


def depth_edges(depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) float32 pixels where valid depth jumps by EDGE_LOG_DEPTH to a valid neighbour."""
    valid = depth > 0
    log_depth = np.log(np.where(valid, depth, 1).astype(np.float32))
    jump_u = np.abs(np.diff(log_depth, axis=1, prepend=log_depth[:, :1])) > EDGE_LOG_DEPTH
    jump_v = np.abs(np.diff(log_depth, axis=0, prepend=log_depth[:1])) > EDGE_LOG_DEPTH
    both_valid_u = valid & np.roll(valid, 1, axis=1)
    both_valid_v = valid & np.roll(valid, 1, axis=0)
    v, u = np.nonzero((jump_u & both_valid_u) | (jump_v & both_valid_v))
    return u.astype(np.float32), v.astype(np.float32)


def colour_edge_distance(color_gray: np.ndarray) -> np.ndarray:
    """(H, W) float32: each pixel's distance to the nearest colour edge (Canny)."""
    edges = cv2.Canny(cv2.GaussianBlur(color_gray, (5, 5), 0), 30, 90)
    return cv2.distanceTransform((edges == 0).astype(np.uint8), cv2.DIST_L2, 3)


def measure_registration(pairs: Sequence[tuple[np.ndarray, np.ndarray]]) -> ColorRegistration:
    """From (colour grey (H, W) uint8, depth (H, W) any unit, 0 = none) pairs of one recording."""
    if not pairs:
        raise ValueError("measuring a colour registration needs at least one colour/depth pair")
    height, width = pairs[0][1].shape
    centre = ((width - 1) / 2, (height - 1) / 2)
    frames = [(depth_edges(depth), colour_edge_distance(gray)) for gray, depth in pairs]

    def cost(scale: float, tx: float, ty: float, every: int) -> float:
        total = count = 0.0
        for (u, v), distance in frames:
            cu = (u[::every] - centre[0]) * scale + centre[0] + tx
            cv = (v[::every] - centre[1]) * scale + centre[1] + ty
            inside = (cu >= 0) & (cu < distance.shape[1] - 1) & (cv >= 0) & (cv < distance.shape[0] - 1)
            total += np.minimum(distance[cv[inside].astype(int), cu[inside].astype(int)], CAP_PX).sum()
            count += np.count_nonzero(inside)
        return total / max(count, 1.0)

    best = (cost(1.0, 0.0, 0.0, 8), 1.0, 0.0, 0.0)
    grids = [  # (scale step, shift step, half-widths in steps, edge subsampling)
        (0.02, 4.0, (6, 10, 8), 8),
        (0.005, 1.0, (4, 4, 4), 2),
        (0.0025, 0.5, (2, 2, 2), 1),
    ]
    for scale_step, shift_step, (ns, nx, ny), every in grids:
        _, s0, x0, y0 = best
        best = (cost(s0, x0, y0, every), s0, x0, y0)
        for scale in s0 + scale_step * np.arange(-ns, ns + 1):
            for tx in x0 + shift_step * np.arange(-nx, nx + 1):
                for ty in y0 + shift_step * np.arange(-ny, ny + 1):
                    candidate = cost(scale, tx, ty, every)
                    if candidate < best[0]:
                        best = (candidate, scale, tx, ty)
    distance, scale, tx, ty = best
    return ColorRegistration(float(scale), (float(tx), float(ty)), centre, float(distance), cost(1.0, 0.0, 0.0, 1))
