"""/v1/robots/{robot_id}/objects: the lifter's registry."""

from fastapi import APIRouter, HTTPException

from liftnav.messages import ObjectInstance
from services.gateway.bus_client import ServiceUnavailable
from services.gateway.deps import BusDep, require_robot, unavailable
from services.gateway.schemas import ObjectOut

router = APIRouter(prefix="/v1/robots", tags=["objects"])


def object_out(instance: ObjectInstance) -> ObjectOut:
    return ObjectOut(
        id=instance.id,
        label=instance.label,
        centroid=list(instance.centroid_world_m),
        aabb_min=list(instance.aabb_min_world_m),
        aabb_max=list(instance.aabb_max_world_m),
        score=instance.score,
        observations=instance.observations,
    )


@router.get("/{robot_id}/objects", response_model=list[ObjectOut])
def read_objects(robot_id: str, bus: BusDep, label: str | None = None) -> list[ObjectOut]:
    """Every object instance the robot's lifter holds, optionally only those of one label."""
    require_robot(bus, robot_id)
    try:
        objects = bus.objects(robot_id)
    except ServiceUnavailable as exc:
        raise unavailable(exc) from None
    return [object_out(o) for o in objects if label is None or o.label == label]


@router.get("/{robot_id}/objects/{object_id}", response_model=ObjectOut)
def read_object(robot_id: str, object_id: int, bus: BusDep) -> ObjectOut:
    require_robot(bus, robot_id)
    try:
        objects = bus.objects(robot_id)
    except ServiceUnavailable as exc:
        raise unavailable(exc) from None
    for instance in objects:
        if instance.id == object_id:
            return object_out(instance)
    raise HTTPException(
        404,
        f"robot {robot_id!r} has no object {object_id}; "
        f"its objects: {', '.join(f'{o.id} ({o.label})' for o in objects) or 'none yet'}.",
    )
