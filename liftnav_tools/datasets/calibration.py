"""A dataset's camera: the intrinsics and depth scale a reader uses, from a file the user names,
else a calibration file in the folder or its parent (Open3D's test sequences keep
`camera_primesense.json` one level up), else the layout's stated default — and then a warning
line says so, since a wrong focal length bends the whole map."""

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from liftnav.messages import CameraIntrinsics

log = logging.getLogger(__name__)

INTRINSICS_FILES = (
    "camera_intrinsic.json",
    "intrinsic.json",
    "intrinsics.json",
    "camera_primesense.json",
    "cam_params.json",
)


@dataclass(frozen=True)
class CameraOverrides:
    """What the user says about the camera (`--intrinsics FILE`, `--depth-scale`), over any file."""

    intrinsics_file: Path | None = None
    depth_scale_per_m: float | None = None


NO_OVERRIDES = CameraOverrides()


@dataclass(frozen=True)
class Camera:
    intrinsics: CameraIntrinsics
    depth_scale_per_m: float
    source: str  # where the intrinsics came from, for the log


def read_intrinsics_file(path: Path) -> tuple[CameraIntrinsics, float | None]:
    """(intrinsics, depth units per metre when the file gives them) from Open3D's
    PinholeCameraIntrinsic JSON (width, height, column-major intrinsic_matrix), NICE-SLAM's
    cam_params.json ({"camera": {w, h, fx, fy, cx, cy, scale}}) or {width, height, fx, fy, cx, cy
    [, depth_scale]}; ValueError naming the file otherwise."""
    try:
        data = json.loads(Path(path).read_text())
        if "intrinsic_matrix" in data:
            matrix = np.array(data["intrinsic_matrix"], float).reshape(3, 3, order="F")
            fields = (data["width"], data["height"], matrix[0, 0], matrix[1, 1], matrix[0, 2], matrix[1, 2])
            scale = None
        else:
            camera = data.get("camera", data)
            width, height = camera.get("width", camera.get("w")), camera.get("height", camera.get("h"))
            fields = (width, height, camera["fx"], camera["fy"], camera["cx"], camera["cy"])
            scale = camera.get("depth_scale", camera.get("scale"))
        width, height, fx, fy, cx, cy = fields
        intrinsics = CameraIntrinsics(
            width_px=int(width), height_px=int(height), fx_px=fx, fy_px=fy, cx_px=cx, cy_px=cy
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(
            f"{path} holds no camera intrinsics LiftNav reads (Open3D's width/height/intrinsic_matrix, "
            f"NICE-SLAM's camera w/h/fx/fy/cx/cy, or width/height/fx/fy/cx/cy): {exc}"
        ) from None
    return intrinsics, None if scale is None else float(scale)


def find_intrinsics_file(root: Path) -> Path | None:
    """The first of INTRINSICS_FILES in the folder, then in its parent."""
    for folder in (root, root.parent):
        for name in INTRINSICS_FILES:
            if (folder / name).is_file():
                return folder / name
    return None


def resolve_camera(
    root: Path,
    overrides: CameraOverrides,
    *,
    default: CameraIntrinsics,
    default_name: str,
    default_is_calibrated: bool = False,
    depth_scale_per_m: float,
    depth_scale_name: str,
) -> Camera:
    """The camera of the dataset at root: the user's file, a file found, or `default` (named
    default_name; a warning unless it is the camera's published calibration, e.g. TUM's
    freiburg cameras); the depth scale: the user's, the file's, or the layout's own
    (depth_scale_name says which)."""
    path = overrides.intrinsics_file or find_intrinsics_file(root)
    file_scale = None
    if path is not None:
        intrinsics, file_scale = read_intrinsics_file(path)
        source = str(path)
    else:
        intrinsics, source = default, default_name
    if path is None and not default_is_calibrated:
        log.warning(
            "%s: no intrinsics file in the folder or its parent (looked for %s); using %s "
            "(fx %.1f, fy %.1f, cx %.1f, cy %.1f at %dx%d): pass --intrinsics FILE if that is not this camera",
            root,
            ", ".join(INTRINSICS_FILES),
            default_name,
            intrinsics.fx_px,
            intrinsics.fy_px,
            intrinsics.cx_px,
            intrinsics.cy_px,
            intrinsics.width_px,
            intrinsics.height_px,
        )
    scale, scale_source = depth_scale_per_m, depth_scale_name
    if overrides.depth_scale_per_m is not None:
        scale, scale_source = overrides.depth_scale_per_m, "--depth-scale"
    elif file_scale is not None:
        scale, scale_source = file_scale, str(path)
    log.info("%s: intrinsics from %s; depth %.1f units per metre (%s)", root, source, scale, scale_source)
    return Camera(intrinsics, scale, source)
