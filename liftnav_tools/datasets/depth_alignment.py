"""Depth aligned to colour: a depth image re-projected into the colour camera with the two
cameras' intrinsics and the extrinsic between them (as librealsense's `rs2::align` does), the
nearest surface kept where several depth pixels land on one colour pixel. A colour camera of a
longer focal length than the depth camera's (a D435: 613 against 390 px) gets more pixels than
there are depth pixels: the holes between landed pixels are filled from their nearest landed
neighbour (3 x 3), never across more than one pixel."""

import cv2
import numpy as np

from liftnav.geometry import backproject, project, transform_points


def depth_in_colour_camera(
    depth_m: np.ndarray,
    depth_matrix: np.ndarray,
    colour_matrix: np.ndarray,
    colour_from_depth: np.ndarray,
    colour_shape_hw: tuple[int, int],
) -> np.ndarray:
    """(H, W) float32 metres in the colour camera's pixels, 0 where no depth lands.
    depth_m: (h, w) metres in the depth camera, 0 = none; colour_from_depth: 4 x 4."""
    v, u = np.nonzero(depth_m > 0)
    points_colour = transform_points(colour_from_depth, backproject(u, v, depth_m[v, u], depth_matrix))
    ahead = points_colour[:, 2] > 0
    points_colour = points_colour[ahead]
    pixels = np.round(project(points_colour, colour_matrix)).astype(np.int64)
    height, width = colour_shape_hw
    inside = (pixels[:, 0] >= 0) & (pixels[:, 0] < width) & (pixels[:, 1] >= 0) & (pixels[:, 1] < height)
    pixels, z = pixels[inside], points_colour[inside, 2]
    order = np.argsort(-z)  # far first, so that the nearest is written last
    aligned = np.zeros(colour_shape_hw, np.float32)
    aligned[pixels[order, 1], pixels[order, 0]] = z[order]
    return fill_single_holes(aligned)


def fill_single_holes(depth_m: np.ndarray) -> np.ndarray:
    """Pixels without depth take the nearest depth among their 3 x 3 neighbours, where there is one."""
    far = np.float32(np.finfo(np.float32).max)
    nearest = cv2.erode(np.where(depth_m > 0, depth_m, far).astype(np.float32), np.ones((3, 3), np.uint8))
    holes = (depth_m == 0) & (nearest < far)
    return np.where(holes, nearest, depth_m).astype(np.float32)
