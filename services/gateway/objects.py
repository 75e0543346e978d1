"""/v1/robots/{robot_id}/objects: the lifter's registry."""

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query

from services.gateway.bus_client import QueryRefused
from services.gateway.deps import BusDep, require_robot
from services.gateway.schemas import ObjectChangeOut, ObjectOut

router = APIRouter(prefix="/v1/robots", tags=["objects"])


@router.get("/{robot_id}/objects", response_model=list[ObjectOut])
def read_objects(
    robot_id: str,
    bus: BusDep,
    label: Annotated[str | None, Query(max_length=64, description="only this label, e.g. tv")] = None,
    near: Annotated[str | None, Query(max_length=100, description="x,y,z in metres: nearest first")] = None,
    radius_m: Annotated[float | None, Query(gt=0, le=1000, description="with near: only within this distance")] = None,
) -> list[ObjectOut]:
    """The object instances the robot's lifter holds, filtered by the lifter itself."""
    require_robot(bus, robot_id)
    try:
        objects = bus.objects(robot_id, label=label, near=near, radius_m=radius_m)
    except QueryRefused as exc:
        raise HTTPException(422, str(exc)) from None
    return [ObjectOut.from_instance(o) for o in objects]


@router.get("/{robot_id}/objects/{object_id}", response_model=ObjectOut)
def read_object(robot_id: str, object_id: int, bus: BusDep) -> ObjectOut:
    require_robot(bus, robot_id)
    objects = bus.objects(robot_id)
    for instance in objects:
        if instance.id == object_id:
            return ObjectOut.from_instance(instance)
    raise HTTPException(
        404,
        f"robot {robot_id!r} has no object {object_id}; "
        f"its objects: {', '.join(f'{o.id} ({o.label})' for o in objects) or 'none yet'}.",
    )


@router.get("/{robot_id}/objects/{object_id}/history", response_model=list[ObjectChangeOut])
def read_object_history(robot_id: str, object_id: int, bus: BusDep) -> list[ObjectChangeOut]:
    """What the registry decided of the object, oldest first: appeared, moved (from, to), missing,
    found, removed, each with the frame's stamp and the evidence; kept after the object is removed."""
    require_robot(bus, robot_id)
    try:
        changes = bus.object_history(robot_id, object_id)
    except QueryRefused as exc:
        raise HTTPException(404, f"{exc}.") from None
    return [ObjectChangeOut.from_change(c) for c in changes]
