"""Negative evidence: which objects a frame should have shown.

An object should have been seen when its box's centre projects inside the image (away from the
border, where a detector cuts objects off), it is near enough to appear at least `min_size_px`
across, and the fused depth there does not stop in front of it (it is not occluded). A frame with
no fused depth at that pixel says nothing either way. The caller compares what should have been
seen with what was detected. A place whose fused depth lies `empty_margin_m` beyond most of the
box's probe points is seen through: the map holds nothing there any more (place_evidence)."""

import warnings
from dataclasses import dataclass

import numpy as np

from liftnav.geometry import invert_rigid, transform_points
from services.lifter.lifting import CameraView


@dataclass(frozen=True)
class VisibilityParams:
    border_fraction: float = 0.08  # of the image's width and height, each side
    min_size_px: float = 24.0  # the box's mean side as it appears, in the frame's pixels
    occlusion_margin_m: float = 0.15  # beyond half the box's diagonal
    window_px: int = 2  # the depth test reads the (2w+1)^2 pixels around the centre
    empty_margin_m: float = 0.1  # fused depth this far beyond a probe point of the box: seen through ...
    behind_margin_m: float = 0.03  # ... or this far beyond where its ray leaves the box (a tv on a wall)
    past_map_m: float = 0.05  # the frame's own depth this far beyond the map's surface in the box: it has gone


def should_see(
    aabb_min_world_m: np.ndarray, aabb_max_world_m: np.ndarray, view: CameraView, params: VisibilityParams
) -> np.ndarray:
    """(N,) bool: for N boxes (N, 3 corners), whether the view shows each one unoccluded."""
    return place_evidence(aabb_min_world_m, aabb_max_world_m, view, params).shown


CORNERS = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)  # of a unit box
# a box's probe points, in its sides from its centre: the centre, a quarter off it each way across
# the floor, and a quarter up
PROBES = np.array([[0, 0, 0], [0.25, 0, 0], [-0.25, 0, 0], [0, 0.25, 0], [0, -0.25, 0], [0, 0, 0.25]])
THROUGH_PROBES = 5  # of the 6, seen through: the place is empty (a table's centre alone sees under it)


@dataclass(frozen=True)
class PlaceEvidence:
    shown: np.ndarray  # (N,) the box unoccluded in view (should_see)
    whole: np.ndarray  # (N,) all its corners in the image: a detector would see it whole
    through: np.ndarray  # (N,) shown, and the fused (or the frame's) depth passes THROUGH_PROBES of its probes


def _project(view: CameraView, points_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 2) pixel coordinates of camera-frame points, and (...) whether each lies in front (z > 0.1 m)."""
    front = points_camera[..., 2] > 0.1
    z = np.where(front, points_camera[..., 2], 1.0)
    uv = points_camera[..., :2] @ view.camera_matrix[:2, :2].T / z[..., None] + view.camera_matrix[:2, 2]
    return uv, front


def _depth_at(view: CameraView, points_camera: np.ndarray, window_px: int, *, frame: bool = False) -> np.ndarray:
    """(...) the median fused depth around each point's pixel, over the (2w+1)^2 window's known
    pixels (0: none known, behind the camera, or outside the image). frame: the nearest of the
    frame's own depth there instead. One frame's pixels are not averaged by fusion: a thin strut
    of a chair is a few of them, the floor behind it the rest, and the median would see through."""
    depth_m = view.frame_depth_m if frame else view.depth_m
    height, width = depth_m.shape
    uv, front = _project(view, points_camera)
    u, v = np.floor(uv[..., 0]).astype(np.int64), np.floor(uv[..., 1]).astype(np.int64)
    inside = front & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    offsets = np.arange(-window_px, window_px + 1)
    rows, cols = v[..., None, None] + offsets[:, None], u[..., None, None] + offsets[None, :]
    outside = (rows < 0) | (rows >= height) | (cols < 0) | (cols >= width)  # the window's part inside counts
    window = depth_m[np.clip(rows, 0, height - 1), np.clip(cols, 0, width - 1)].astype(np.float64)
    window[outside | (window <= 0)] = np.nan
    window = window.reshape(*u.shape, len(offsets) ** 2)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a window with nothing known: nan, then 0
        depths = np.nanmin(window, axis=-1) if frame else np.nanmedian(window, axis=-1)
    return np.where(inside & np.isfinite(depths), depths, 0.0)


def _exit_depth_m(view: CameraView, points_world_m: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The camera depth (z) where the ray to each point leaves the box: its far side along the ray."""
    origin = np.asarray(view.world_from_camera, float)[:3, 3]
    direction = points_world_m - origin
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.stack([(low - origin) / direction, (high - origin) / direction])  # (2, P, 3), in units of the ray
    exits = t.max(axis=0)  # (P, 3): where it leaves each slab
    leave = np.where(np.isfinite(exits), exits, np.inf).min(axis=1)  # the first slab it leaves
    exit_world = origin + leave[:, None] * direction
    return transform_points(invert_rigid(view.world_from_camera), exit_world)[:, 2]


def place_evidence(
    aabb_min_world_m: np.ndarray, aabb_max_world_m: np.ndarray, view: CameraView, params: VisibilityParams
) -> PlaceEvidence:
    """What the view says of each box's place (PlaceEvidence)."""
    aabb_min_world_m, aabb_max_world_m = np.atleast_2d(aabb_min_world_m), np.atleast_2d(aabb_max_world_m)
    n = len(aabb_min_world_m)
    whole, through = np.zeros(n, bool), np.zeros(n, bool)
    if n == 0:
        return PlaceEvidence(np.zeros(0, bool), whole, through)
    height, width = view.depth_m.shape
    camera_from_world = invert_rigid(view.world_from_camera)
    centres_camera = transform_points(camera_from_world, (aabb_min_world_m + aabb_max_world_m) / 2)
    z = centres_camera[:, 2]
    seen = z > 0.1
    safe_z = np.where(seen, z, 1.0)
    uv = centres_camera[:, :2] @ view.camera_matrix[:2, :2].T / safe_z[:, None] + view.camera_matrix[:2, 2]
    border_u, border_v = params.border_fraction * width, params.border_fraction * height
    seen &= (uv[:, 0] >= border_u) & (uv[:, 0] < width - border_u)
    seen &= (uv[:, 1] >= border_v) & (uv[:, 1] < height - border_v)
    sides = aabb_max_world_m - aabb_min_world_m
    seen &= sides.mean(axis=1) * view.camera_matrix[0, 0] * view.pixel_scale / safe_z >= params.min_size_px
    half_diagonal = np.linalg.norm(sides, axis=1) / 2
    candidates = np.flatnonzero(seen)
    # Unknown depth says nothing; a surface well in front of the box hides it.
    depth_m = _depth_at(view, centres_camera[candidates], params.window_px)
    reach_m = z[candidates] - half_diagonal[candidates] - params.occlusion_margin_m
    seen[candidates] = (depth_m > 0) & (depth_m >= reach_m)
    shown = np.flatnonzero(seen)
    if len(shown) == 0:
        return PlaceEvidence(seen, whole, through)
    low, sides_shown = aabb_min_world_m[shown], sides[shown]
    corners_camera = transform_points(camera_from_world, (low[:, None] + CORNERS * sides_shown[:, None]).reshape(-1, 3))
    corner_uv, front = _project(view, corners_camera.reshape(len(shown), 8, 3))
    in_image = front & np.all((corner_uv >= 0) & (corner_uv < [width, height]), axis=-1)
    whole[shown] = np.all(in_image, axis=1)
    # seen through: a probe outside the image does not pass
    probes_world = low[:, None] + sides_shown[:, None] / 2 + PROBES * sides_shown[:, None]  # (n, 6, 3)
    probes_camera = transform_points(camera_from_world, probes_world.reshape(-1, 3)).reshape(len(shown), -1, 3)
    depths = _depth_at(view, probes_camera, params.window_px)
    exit_m = np.stack([
        _exit_depth_m(view, probes_world[k], aabb_min_world_m[i], aabb_max_world_m[i]) for k, i in enumerate(shown)
    ])  # fmt: skip
    beyond_m = np.minimum(probes_camera[..., 2] + params.empty_margin_m, exit_m + params.behind_margin_m)
    passes = (depths > 0) & (depths >= beyond_m)
    if view.frame_depth_m is not None:  # what the camera sees now, before the map follows (it lags)
        frame = _depth_at(view, probes_camera, params.window_px, frame=True)
        passes |= (frame > 0) & (frame >= beyond_m)
        # the map's surface in the box, and the frame sees past it: that surface has gone, though
        # what is behind lies too near to pass the box (a thin thing off a wall, its box to the wall)
        in_box = (depths > 0) & (depths <= exit_m + params.behind_margin_m)
        passes |= in_box & (frame > 0) & (frame >= depths + params.past_map_m)
    through[shown] = np.count_nonzero(passes, axis=1) >= THROUGH_PROBES
    return PlaceEvidence(seen, whole, through)
