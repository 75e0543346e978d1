"""Camera paths that cover a world: a slow orbit looking outwards at each of the world's camera
stations in turn (one for an open room, one per room or corridor otherwise), the pitch swinging
down and up: steeply enough (1 rad) that the floor around the station is seen too, and a little
upwards, so the map has no unobserved disc under the camera nor wedges between the orbits."""

import numpy as np

from liftnav.geometry import look_at

# Bumped whenever the path changes, so that cached renders are redone (World.fingerprint).
CAMERA_PATH_VERSION = 3


def station_path(stations, *, n_frames: int, height_m: float = 1.4) -> list[np.ndarray]:
    """Orbits at each (x, y, radius_m) station, the frames shared out evenly."""
    if not stations:
        raise ValueError("a camera path needs at least one station")
    counts = np.diff(np.round(np.linspace(0, n_frames, len(stations) + 1)).astype(int))
    poses = []
    for (x, y, radius_m), count in zip(stations, counts):
        poses += orbit_path((x, y), n_frames=int(count), height_m=height_m, radius_m=radius_m)
    return poses


def orbit_path(
    centre_xy_m,
    *,
    n_frames: int,
    height_m: float = 1.4,
    radius_m: float = 0.6,
    turns: int = 2,
    pitch_range_rad=(0.15, -1.0),
) -> list[np.ndarray]:
    """world_from_camera poses (OpenCV convention) around a centre, looking away from it.

    The pitch runs 2 turns + 1 cycles over the path, so each azimuth is seen at opposite phases
    on consecutive turns (shallow and steep), never only one way."""
    if n_frames < 2:
        raise ValueError("a camera path needs at least 2 frames")
    centre = np.array([centre_xy_m[0], centre_xy_m[1], height_m])
    poses = []
    for i in range(n_frames):
        s = i / (n_frames - 1)
        angle = 2 * np.pi * turns * s
        outward = np.array([np.cos(angle), np.sin(angle), 0.0])
        swing = 0.5 * (1 - np.cos(2 * np.pi * (2 * turns + 1) * s))
        pitch = pitch_range_rad[0] + (pitch_range_rad[1] - pitch_range_rad[0]) * swing
        eye = centre + radius_m * outward
        target = eye + outward * np.cos(pitch) + np.array([0.0, 0.0, np.sin(pitch)])
        poses.append(look_at(eye, target))
    return poses
