"""Which way is up: LiftNav's world frame has z up (the map's slices, the planner's heights, the
floor plan). Data whose frame has another up axis is rotated into one that has z up: a named
axis (`z`, `y`, `-y`, ...) or, for `auto`, the floor found in the first frames (floor.py).
"""

import numpy as np

UP_AXES = {
    "x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}
AUTO = "auto"
UP_AXIS_CHOICES = (AUTO, "z", "y", "-y", "x", "-x", "-z")


def z_up_from(up_world: np.ndarray) -> np.ndarray:
    """The 4x4 rotation taking the vector up_world (any length) onto +z by the shortest turn:
    zup_from_world, so that zup_from_world @ world_from_camera is a pose in a frame with z up."""
    up = np.asarray(up_world, float)
    up = up / np.linalg.norm(up)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(up, z)
    sin, cos = np.linalg.norm(axis), float(up @ z)
    rotation = np.eye(3)
    if sin < 1e-12:
        if cos < 0:  # upside down: half a turn about x
            rotation = np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / sin
        skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rotation = np.eye(3) + sin * skew + (1 - cos) * skew @ skew
    zup_from_world = np.eye(4)
    zup_from_world[:3, :3] = rotation
    return zup_from_world


def z_up_from_axis(name: str) -> np.ndarray:
    """zup_from_world for a named up axis (UP_AXES)."""
    try:
        return z_up_from(np.asarray(UP_AXES[name]))
    except KeyError:
        raise ValueError(f"unknown up axis {name!r}; choose one of {', '.join(UP_AXES)}") from None
