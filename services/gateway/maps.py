"""/v1/robots/{robot_id}/map: the planning map's geometry, a z-slice of it as PNG (unknown grey,
free white, occupied black; +x right, +y up), and POST .../map/snapshot to have the mapper save
its map now (a write token)."""

from typing import Annotated

import cv2
import numpy as np
from fastapi import APIRouter, HTTPException, Query, Response

from liftnav.map_grid import RobotMap
from liftnav.messages import STORAGE_ERROR, MapSlices
from services.gateway.bus_client import QueryRefused
from services.gateway.deps import BusDep, require_robot
from services.gateway.schemas import MapOut, SnapshotOut

router = APIRouter(prefix="/v1/robots", tags=["maps"])
STATE_GREY = {MapSlices.UNKNOWN: 184, MapSlices.FREE: 255, MapSlices.OCCUPIED: 32}
STATE_NAMES = {MapSlices.UNKNOWN: "unknown", MapSlices.FREE: "free", MapSlices.OCCUPIED: "occupied"}


def _map_of(bus, robot_id: str) -> RobotMap:
    require_robot(bus, robot_id)
    robot_map = bus.maps.get(robot_id)
    if robot_map is None:
        raise HTTPException(404, f"no map of robot {robot_id!r} yet: is its mapper running and fed frames?")
    return robot_map


@router.get("/{robot_id}/map", response_model=MapOut)
def read_map(robot_id: str, bus: BusDep) -> MapOut:
    robot_map = _map_of(bus, robot_id)
    return MapOut(
        robot_id=robot_id,
        map_version=robot_map.version,
        origin=robot_map.origin_world_m.tolist(),
        cell_size_m=robot_map.cell_size_m,
        shape=list(robot_map.states.shape),
    )


@router.get("/{robot_id}/map.png", response_class=Response, responses={200: {"content": {"image/png": {}}}})
def read_map_png(
    robot_id: str,
    bus: BusDep,
    z_m: Annotated[
        float | None,
        Query(
            ge=-100, le=100, description="height of the slice, world frame, metres (default: the robot's height now)"
        ),
    ] = None,
    pixels_per_cell: Annotated[int, Query(ge=1, le=16)] = 4,
) -> Response:
    """The map's z-slice at z_m (by default at the height the robot flies at now, within the map)
    as a PNG; the image's lower-left corner is the map origin; X-Slice-Z-M says which height."""
    robot_map = _map_of(bus, robot_id)
    bottom = robot_map.origin_world_m[2]
    if z_m is None:
        top = bottom + (robot_map.states.shape[2] - 0.5) * robot_map.cell_size_m
        z_m = float(np.clip(bus.position_of(robot_id)[2], bottom + 0.5 * robot_map.cell_size_m, top))
    k = int(np.floor((z_m - bottom) / robot_map.cell_size_m))
    if not 0 <= k < robot_map.states.shape[2]:
        top = robot_map.origin_world_m[2] + robot_map.states.shape[2] * robot_map.cell_size_m
        raise HTTPException(
            422, f"z_m={z_m} is outside the map, which spans {robot_map.origin_world_m[2]:.2f} to {top:.2f} m."
        )
    grey = np.full(robot_map.states.shape[:2], STATE_GREY[MapSlices.UNKNOWN], np.uint8)
    for state, value in STATE_GREY.items():
        grey[robot_map.states[:, :, k] == state] = value
    image = np.flipud(grey.T)  # rows from +y down, columns along +x
    image = np.kron(image, np.ones((pixels_per_cell, pixels_per_cell), np.uint8))
    ok, png = cv2.imencode(".png", image)
    if not ok:
        raise HTTPException(500, "the map slice could not be encoded as PNG")
    headers = {
        "X-Map-Version": str(robot_map.version),
        "X-Slice-Z-M": f"{z_m:.3f}",
        "X-Legend": ",".join(f"{STATE_NAMES[s]}={grey}" for s, grey in STATE_GREY.items()),  # for a key
    }
    return Response(png.tobytes(), media_type="image/png", headers=headers)


@router.post("/{robot_id}/map/snapshot", response_model=SnapshotOut)
def create_snapshot(robot_id: str, bus: BusDep) -> SnapshotOut:
    """The robot's mapper saves its TSDF and planning grid now; it resumes from them after a restart."""
    require_robot(bus, robot_id)
    try:
        path = bus.snapshot(robot_id)
    except QueryRefused as exc:
        status = 507 if str(exc).startswith(STORAGE_ERROR) else 409  # its disk, or no snapshot folder
        raise HTTPException(status, f"the mapper of {robot_id} did not save: {exc}.") from None
    return SnapshotOut(robot_id=robot_id, path=path)
