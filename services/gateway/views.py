"""/v1/robots/{robot_id}/view.png: the robot's Gaussian splat seen from a pose, a photo view of the
map (by default from the robot's own camera pose, the pose LiftNav robots publish); and
/v1/robots/{robot_id}/splat.ply: the splat itself in the standard 3DGS layout, for splat viewers;
/v1/robots/{robot_id}/camera: the robot's own camera, its latest colour image as it streamed it."""

import logging
from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Response

from liftnav import keys
from liftnav.bus_queries import QueryRefused, ServiceTimeout, ServiceUnavailable
from liftnav.geometry import look_at
from liftnav.messages import CameraIntrinsics, SplatRenderRequest
from services.gateway.deps import BusDep, require_robot

log = logging.getLogger(__name__)
router = APIRouter(prefix="/v1/robots", tags=["views"])
PNG = {200: {"content": {"image/png": {}}}}
MAX_COORDINATE_M = 10_000.0


def _point(text: str, name: str) -> np.ndarray:
    try:
        point = np.array([float(v) for v in text.split(",")])
    except ValueError:
        point = np.zeros(0)
    if point.shape != (3,) or not np.isfinite(point).all():
        raise HTTPException(422, f"{name}={text!r} is not a point: give x,y,z in metres, world frame (e.g. 1.5,2,1.2).")
    if np.abs(point).max() > MAX_COORDINATE_M:
        raise HTTPException(422, f"{name}={text!r} is more than {MAX_COORDINATE_M:.0f} m from the world's origin.")
    return point


def camera_pose(bus, robot_id: str, position: str | None, target: str | None) -> np.ndarray:
    """world_from_camera (OpenCV) from position and look_at, each defaulting to the robot's pose."""
    pose = bus.robots().get(robot_id)
    robot = None if pose is None else np.asarray(pose.world_from_base)
    if robot is None and (position is None or target is None):
        raise HTTPException(404, f"robot {robot_id!r} has published no pose yet: give both position and look_at.")
    if position is None and target is None:
        return robot
    eye = robot[:3, 3] if position is None else _point(position, "position")
    goal = eye + robot[:3, 2] if target is None else _point(target, "look_at")  # ahead: the camera's z
    try:
        return look_at(eye, goal)
    except ValueError:
        if np.linalg.norm(goal - eye) < 1e-9:
            raise HTTPException(422, "position and look_at are the same point: the view has no direction.") from None
        return look_at(eye, goal, up_world=(0.0, 1.0, 0.0))  # straight down or up: +y is the image's top


@router.get("/{robot_id}/view.png", response_class=Response, responses=PNG)
def read_view(
    robot_id: str,
    bus: BusDep,
    position: Annotated[str | None, Query(description="x,y,z world metres (default: the robot's camera)")] = None,
    look_at_point: Annotated[
        str | None, Query(alias="look_at", description="x,y,z world metres (default: ahead of the robot's camera)")
    ] = None,
    width: Annotated[int, Query(ge=16, le=1280)] = 320,
    height: Annotated[int, Query(ge=16, le=960)] = 240,
    hfov_deg: Annotated[float, Query(gt=10, lt=150)] = 75.0,
) -> Response:
    """What a camera there would see, rendered from the robot's Gaussian splat; where no splatter
    runs, the TSDF's fused colour (X-View-Source: tsdf, X-View-Note says so). X-Gaussians and
    X-Render-Ms say how; X-World-From-Camera is the pose used (row-major)."""
    require_robot(bus, robot_id)
    world_from_camera = camera_pose(bus, robot_id, position, look_at_point)
    request = SplatRenderRequest(
        robot_id=robot_id,
        world_from_camera=world_from_camera.tolist(),
        intrinsics=CameraIntrinsics.pinhole(width, height, np.deg2rad(hfov_deg)),
    )
    pose = ",".join(f"{v:.6g}" for v in world_from_camera.reshape(-1))
    try:
        view = bus.splat_view(request)
    except QueryRefused as exc:
        raise HTTPException(409, f"the splatter of {robot_id} cannot render yet: {exc}.") from None
    except ServiceUnavailable as no_splatter:  # the map's own colour instead, and the reply says so
        try:
            fused = bus.map_view(request)
        except (QueryRefused, ServiceUnavailable, ServiceTimeout) as exc:
            raise HTTPException(503, f"{no_splatter}; the map's own view could not be had either: {exc}.") from None
        log.info("no splatter runs for %s: the photo view is the TSDF's fused colour", robot_id)
        note = f"no splatter runs for {robot_id} (liftnav up --with splatter): the TSDF's fused colour"
        headers = {"X-View-Source": "tsdf", "X-View-Note": note, "X-Gaussians": "0",
                   "X-Render-Ms": f"{fused.render_ms:.1f}", "X-World-From-Camera": pose}  # fmt: skip
        return Response(fused.color_png, media_type="image/png", headers=headers)
    headers = {"X-View-Source": "splat", "X-Gaussians": str(view.gaussians), "X-Render-Ms": f"{view.render_ms:.1f}",
               "X-World-From-Camera": pose}  # fmt: skip
    return Response(view.color_png, media_type="image/png", headers=headers)


@router.get("/{robot_id}/splat.ply", response_class=Response,
            responses={200: {"content": {"application/octet-stream": {}}}})  # fmt: skip
def read_splat(robot_id: str, bus: BusDep) -> Response:
    """The robot's splat as it is now: a binary 3DGS .ply (x y z, f_dc, opacity logit, log scales, rotation)."""
    require_robot(bus, robot_id)
    try:
        data = bus.splat_ply(robot_id)
    except QueryRefused as exc:
        raise HTTPException(409, f"the splatter of {robot_id} has no splat to give: {exc}.") from None
    headers = {"Content-Disposition": f'attachment; filename="splat-{robot_id}.ply"'}
    return Response(data, media_type="application/octet-stream", headers=headers)


@router.get("/{robot_id}/camera", response_class=Response,
            responses={200: {"content": {"image/jpeg": {}, "image/png": {}}}})  # fmt: skip
def read_camera(robot_id: str, bus: BusDep) -> Response:
    """The robot's latest colour image, as its RGB-D stream carried it (JPEG or PNG); X-Frame-Id,
    X-Frame-Age-S and X-World-From-Camera (row-major) say which. The stream is watched while this
    is asked for (services/gateway/camera.py): poll it, a few times a second at most."""
    require_robot(bus, robot_id)
    latest = bus.camera.latest(robot_id)
    if latest is None:
        raise HTTPException(404, f"no camera frame from {robot_id} yet: nothing streams on {keys.rgbd(robot_id)}.")
    frame, age_s = latest
    headers = {
        "X-Frame-Id": str(frame.frame_id),
        "X-Frame-Age-S": f"{age_s:.2f}",
        "X-World-From-Camera": ",".join(f"{v:.6g}" for v in np.asarray(frame.world_from_camera).reshape(-1)),
        "Cache-Control": "no-store",
    }
    return Response(frame.color, media_type=f"image/{frame.color_encoding}", headers=headers)
