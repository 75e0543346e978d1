"""Camera paths that cover a room: a slow orbit looking outwards, the pitch swinging down and up."""

import numpy as np

from liftnav.geometry import look_at


def orbit_path(
    room_size_m,
    *,
    n_frames: int,
    height_m: float = 1.4,
    radius_m: float = 0.6,
    turns: float = 1.25,
    pitch_range_rad=(-0.05, -0.55),
) -> list[np.ndarray]:
    """world_from_camera poses (OpenCV convention) around the room centre, looking away from it."""
    if n_frames < 2:
        raise ValueError("a camera path needs at least 2 frames")
    centre = np.array([room_size_m[0] / 2, room_size_m[1] / 2 + 0.3, height_m])
    poses = []
    for i in range(n_frames):
        s = i / (n_frames - 1)
        angle = 2 * np.pi * turns * s
        outward = np.array([np.cos(angle), np.sin(angle), 0.0])
        pitch = pitch_range_rad[0] + (pitch_range_rad[1] - pitch_range_rad[0]) * 0.5 * (1 - np.cos(6 * np.pi * s))
        eye = centre + radius_m * outward
        target = eye + outward * np.cos(pitch) + np.array([0.0, 0.0, np.sin(pitch)])
        poses.append(look_at(eye, target))
    return poses
