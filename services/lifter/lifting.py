"""Lifting 2D detections into 3D (paper III-A): back-project a detection's pixels with the fused
depth, p_W = T_WB (D(u, v) K^-1 [u v 1]^T), and take the median as the detection's point.
A mask says which pixels are the object; a box alone (a detector without masks) says less: the
object is the surface its central pixels see, never the wall behind it (lift_box)."""

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from liftnav.geometry import backproject, transform_points

EDGE_PX = 2  # a mask's rim, left out of placing the object (the sim detector's masks jitter by 2 px)
GAP_M = 0.15  # a gap in a mask's depths this wide: beyond it lies something else
SURFACE_SAMPLES = 2000
BOX_CENTRE_SHARE = 0.5  # a box's central region: this share of its width and height, about its centre
BOX_SURFACE_SHARE = 0.25  # the nearest surface holding this share of the central pixels is the object
POINT_SAMPLES = 1000  # a mask's pixels a point and box are computed from (every k-th: a close couch has 20,000)
LAGS_M = 0.05  # the frame's own depth nearer than the map's by this (plus LAGS_SHARE of it): the map lags there
LAGS_SHARE = 0.02  # of the frame's depth: a depth camera's noise grows with the distance


@dataclass(frozen=True)
class CameraView:
    """What the lifter knows of one frame: when it was taken, the fused depth (metres, 0 = none),
    the pinhole matrix and the camera's pose, and the frame's own depth where the mapper sent it
    (what the camera sees now, before the map follows). A downsampled view keeps every
    `pixel_scale`-th pixel (its matrix scaled to match)."""

    stamp_ns: int
    depth_m: np.ndarray  # (H, W)
    camera_matrix: np.ndarray  # (3, 3)
    world_from_camera: np.ndarray  # (4, 4)
    pixel_scale: int = 1  # pixels of the frame per pixel of depth_m
    frame_depth_m: np.ndarray | None = None  # (H, W) like depth_m

    @property
    def position_world_m(self) -> np.ndarray:
        return np.asarray(self.world_from_camera, float)[:3, 3]

    def downsampled(self, max_width_px: int) -> "CameraView":
        """The same view with at most max_width_px columns (what is kept of past frames)."""
        step = max(1, -(-self.depth_m.shape[1] // max_width_px))
        if step == 1:
            return self
        camera_matrix = np.asarray(self.camera_matrix, float).copy()
        camera_matrix[:2] /= step
        return CameraView(
            self.stamp_ns,
            np.ascontiguousarray(self.depth_m[::step, ::step]),
            camera_matrix,
            np.asarray(self.world_from_camera, float),
            self.pixel_scale * step,
            None if self.frame_depth_m is None else np.ascontiguousarray(self.frame_depth_m[::step, ::step]),
        )


@dataclass(frozen=True)
class Observation:
    label: str
    score: float
    point_world_m: np.ndarray  # (3,) median of the back-projected pixels
    aabb_min_world_m: np.ndarray  # (3,) 5th percentile per axis
    aabb_max_world_m: np.ndarray  # (3,) 95th percentile per axis
    stamp_ns: int
    camera_world_m: np.ndarray | None  # (3,) where the camera was; None: not known (stored before it was)
    cut_by_frame: bool = False  # the mask meets the image's border: the object may go on past the box


def lift_pixels(
    mask: np.ndarray,
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    world_from_camera: np.ndarray,
    *,
    min_pixels: int = 10,
):
    """(point, aabb_min, aabb_max) in the world frame of the mask's pixels with depth, or None.

    Where the object is, its inner pixels say (EDGE_PX in from the mask's rim): at the rim the
    fused surface of whatever lies beside or in front bleeds in, and a mask seen mostly through a
    gap (a chair behind a row of chairs, a far tv through a door) is all rim, its median a point
    between objects; a mask without min_pixels inner pixels with depth is not lifted. Of what the
    mask's pixels see, the object is the surface at the inner pixels' median depth, continuous in
    depth (no gap of GAP_M in the sorted depths): what lies behind a gap is seen past the object,
    between a chair's legs, over an edge, through a backrest. The point is the median of the
    inner pixels on it, the box spans the whole mask's (a chair's thin legs are rim)."""
    mask = np.asarray(mask, bool)
    rows, columns = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return None
    top, left = max(rows[0] - EDGE_PX, 0), max(columns[0] - EDGE_PX, 0)  # the mask's box, a rim wider
    window = (slice(top, rows[-1] + EDGE_PX + 1), slice(left, columns[-1] + EDGE_PX + 1))
    mask, depth_m = mask[window], depth_m[window]
    kernel = np.ones((2 * EDGE_PX + 1, 2 * EDGE_PX + 1), np.uint8)
    # The image's border replicated: where the frame cuts a mask, the mask has no rim.
    inner = cv2.erode(mask.view(np.uint8), kernel, borderType=cv2.BORDER_REPLICATE).view(bool)
    inner &= depth_m > 0
    if np.count_nonzero(inner) < min_pixels:
        return None
    near_m, far_m = _surface_depths(depth_m[mask & (depth_m > 0)], float(np.median(depth_m[inner])))
    on_surface = (depth_m >= near_m) & (depth_m <= far_m)
    points = _world_points(inner & on_surface, depth_m, camera_matrix, world_from_camera, (top, left))
    if len(points) == 0:  # no inner pixel on that surface (a guard: the surface holds the median)
        return None
    whole = _world_points(mask & on_surface, depth_m, camera_matrix, world_from_camera, (top, left))
    (point,) = percentiles_per_axis(points, (50,))
    low, high = percentiles_per_axis(whole, (5, 95))
    return point, low, high


def lift_box(
    box_mask: np.ndarray,
    depth_m: np.ndarray,
    camera_matrix: np.ndarray,
    world_from_camera: np.ndarray,
    *,
    min_pixels: int = 10,
):
    """(point, aabb_min, aabb_max) in the world frame of a box-only detection, or None.

    A box holds its object and whatever shows around and through it: the wall behind a tv's
    corners, the floor between a chair's legs, the room past a table's edge. The object is what
    the box's central pixels (BOX_CENTRE_SHARE of its width and height) see: of the surfaces
    they see (runs of depth without a GAP_M gap), the nearest that holds BOX_SURFACE_SHARE of
    them (a chair's backrest before the wall seen through it), else the one holding most. The
    point is the median of the central pixels on it; the box spans the whole box's pixels at
    that surface's depths. None without min_pixels central pixels with depth."""
    rows, columns = np.flatnonzero(box_mask.any(axis=1)), np.flatnonzero(box_mask.any(axis=0))
    if len(rows) == 0:
        return None
    window = (slice(rows[0], rows[-1] + 1), slice(columns[0], columns[-1] + 1))
    depth_m = depth_m[window]
    height, width = depth_m.shape
    margin_rows, margin_columns = (round(n * (1 - BOX_CENTRE_SHARE) / 2) for n in (height, width))
    centre = np.zeros(depth_m.shape, bool)
    centre[margin_rows : height - margin_rows, margin_columns : width - margin_columns] = True
    centre &= depth_m > 0
    if np.count_nonzero(centre) < min_pixels:
        return None
    near_m, far_m = _object_surface(depth_m[centre])
    on_surface = (depth_m >= near_m) & (depth_m <= far_m)
    corner = (int(rows[0]), int(columns[0]))
    points = _world_points(centre & on_surface, depth_m, camera_matrix, world_from_camera, corner)
    whole = _world_points(on_surface, depth_m, camera_matrix, world_from_camera, corner)
    (point,) = percentiles_per_axis(points, (50,))
    low, high = percentiles_per_axis(whole, (5, 95))
    return point, low, high


def _object_surface(depths_m: np.ndarray) -> tuple[float, float]:
    """(nearest, farthest) depth of the surface a box's central depths put its object on: the
    nearest run without a GAP_M gap holding BOX_SURFACE_SHARE of them, else the largest run."""
    ordered, starts, ends = _depth_runs(depths_m)
    sizes = ends - starts + 1
    large = np.flatnonzero(sizes >= BOX_SURFACE_SHARE * len(ordered))
    run = large[0] if len(large) else int(np.argmax(sizes))
    return float(ordered[starts[run]]), float(ordered[ends[run]])


def percentiles_per_axis(values: np.ndarray, qs: tuple[float, ...]) -> list[np.ndarray]:
    """np.percentile(values, q, axis=0) for each q (linear interpolation) by one sort: np.percentile's
    own overhead, ~60 us a call, was a third of lifting a mask and most of a crowded room's
    re-clustering."""
    ordered = np.sort(values, axis=0)
    result = []
    for q in qs:
        position = q / 100.0 * (len(ordered) - 1)
        below = int(np.floor(position))
        above = min(below + 1, len(ordered) - 1)
        result.append(ordered[below] + (position - below) * (ordered[above] - ordered[below]))
    return result


def _surface_depths(depths_m: np.ndarray, at_m: float) -> tuple[float, float]:
    """(nearest, farthest) of the depths that run on from at_m without a gap of GAP_M."""
    ordered, starts, ends = _depth_runs(depths_m)
    run = min(int(np.searchsorted(ends, np.searchsorted(ordered, at_m))), len(ends) - 1)
    return float(min(ordered[starts[run]], at_m)), float(max(ordered[ends[run]], at_m))


def _depth_runs(depths_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sorted sample of at most SURFACE_SAMPLES of the depths, first and last index of each run of
    it without a GAP_M gap), the runs nearest first."""
    step = max(1, len(depths_m) // SURFACE_SAMPLES)
    ordered = np.sort(depths_m[::step])
    ends = np.append(np.flatnonzero(np.diff(ordered) > GAP_M), len(ordered) - 1)  # a gap after each but the last
    starts = np.insert(ends[:-1] + 1, 0, 0)
    return ordered, starts, ends


def _world_points(pixels, depth_m, camera_matrix, world_from_camera, corner_px: tuple[int, int]) -> np.ndarray:
    """The world points of a window's pixels (its top-left corner at corner_px = (row, column) of
    the image), every k-th of them where there are more than POINT_SAMPLES."""
    v, u = np.nonzero(pixels)
    step = max(1, len(v) // POINT_SAMPLES)
    v, u = v[::step], u[::step]
    camera_points = backproject(u + corner_px[1], v + corner_px[0], depth_m[v, u], camera_matrix)
    return transform_points(world_from_camera, camera_points)


def current_depth(view: CameraView) -> np.ndarray:
    """The fused depth, without the pixels where the frame's own depth (when the view has it) sees
    a surface nearer than the map's by LAGS_M + LAGS_SHARE of the depth: there the map lags what the
    camera sees (a surface it holds from poses since corrected, a drifted copy of a wall bridging a
    table's edge to the wall behind it, an object not fused yet). Such pixels lift nothing; the
    frame's depth is not put in their place (its holes and noise are what fusion smooths: with it,
    the demo's objects lay 0.157 m off instead of 0.090 m)."""
    if view.frame_depth_m is None:
        return view.depth_m
    frame_m = view.frame_depth_m
    lags = (frame_m > 0) & (view.depth_m - frame_m > LAGS_M + LAGS_SHARE * frame_m)
    return np.where(lags, 0.0, view.depth_m).astype(view.depth_m.dtype, copy=False)


def lift_detections(
    detections: Iterable[tuple[str, float, np.ndarray, bool]], view: CameraView, *, min_pixels: int = 10
) -> list[Observation]:
    """A frame's detections (label, score, full-image mask, whether the mask is only the box) as
    observations; those without enough pixels with depth are left out."""
    observations = []
    depth_m = current_depth(view)
    for label, score, mask, box_only in detections:
        lift = lift_box if box_only else lift_pixels
        lifted = lift(mask, depth_m, view.camera_matrix, view.world_from_camera, min_pixels=min_pixels)
        if lifted is not None:
            cut = bool(mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())
            observations.append(Observation(label, score, *lifted, view.stamp_ns, view.position_world_m, cut))
    return observations
