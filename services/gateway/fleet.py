"""/v1/robots (the fleet, each robot's status) and /v1/services (every service instance on the
bus: name, robot, host, device, version, alive, message rates; and, where a supervisor runs the
services, each one's restarts and state — an instance waiting out its back-off is listed too)."""

import time

from fastapi import APIRouter

from liftnav.robot_description import disagreement
from services.gateway.auth import PrincipalDep
from services.gateway.bus_client import GatewayBus
from services.gateway.deps import BusDep, require_robot
from services.gateway.schemas import RobotOut, ServiceOut

router = APIRouter(tags=["fleet"])


def _supervised(entries: list[dict]) -> dict[tuple[str, int], dict]:
    """(host, pid) -> the supervisor's record of that process, from every supervisor's status."""
    records = {}
    for entry in entries:
        if entry["service"] == "supervisor":
            status = entry.get("status", {})
            for instance, record in status.get("instances", {}).items():
                records[(status.get("host"), record["pid"])] = {"instance_name": instance, **record}
    return records


def service_rows(bus: GatewayBus, entries: list[dict] | None = None) -> list[ServiceOut]:
    """The services table, from the bus's presence and status answers (`entries`, asked once)."""
    entries = bus.services() if entries is None else entries
    supervised = _supervised(entries)
    rows = []
    for entry in entries:
        status = entry.get("status", {})
        host, _, pid = entry["instance"].rpartition("-")
        rates = status.get("rates_hz", {})
        rows.append(
            ServiceOut(
                name=entry["service"],
                instance=entry["instance"],
                robot_id=str(status.get("robot_id", "*")),
                host=status.get("host", host),
                pid=int(status.get("pid", pid or 0)),
                device=status.get("device", "CPU"),
                version=status.get("version"),
                alive=entry["alive"],
                uptime_s=status.get("uptime_s"),
                received_per_s=round(sum(rates.values()), 2),
                received=sum(status.get("received", {}).values()),
                dropped=sum(status.get("dropped", {}).values()),
            )
        )
        record = supervised.pop((rows[-1].host, rows[-1].pid), None)
        if record is not None:
            rows[-1] = rows[-1].model_copy(
                update={
                    "state": record["state"],
                    "restarts": record["restarts"],
                    "last_exit_code": record["last_exit_code"],
                }
            )
    for (host, pid), record in supervised.items():  # down: exited, or started and not up yet
        state = record["state"] if record["state"] in ("backing_off", "failed") else "starting"
        rows.append(
            ServiceOut(
                name=record["service"],
                instance=f"{host}-{pid}",
                robot_id=record["robot_id"],
                host=host,
                pid=pid,
                device="CPU",
                version=None,
                alive=False,
                uptime_s=None,
                received_per_s=0.0,
                received=0,
                dropped=0,
                state=state,
                restarts=record["restarts"],
                last_exit_code=record["last_exit_code"],
                restart_in_s=record["restart_in_s"],
            )
        )
    return rows


def descriptions_of(entries: list[dict], robot_id: str) -> dict[str, dict]:
    """service name -> the description of robot_id it uses, from the services' statuses."""
    described = {}
    for entry in entries:
        description = entry.get("status", {}).get("robot_descriptions", {}).get(robot_id)
        if entry["alive"] and description is not None:
            described[entry["service"]] = description
    return described


def robot_out(bus: GatewayBus, robot_id: str, entries: list[dict]) -> RobotOut:
    services = service_rows(bus, entries)
    pose = bus.robots()[robot_id]
    now_ns = time.time_ns()
    robot_map = bus.maps.held(robot_id)
    map_stamp = bus.maps.stamp_ns(robot_id)
    registry = bus.registry(robot_id)
    return RobotOut(
        robot_id=robot_id,
        position=[row[3] for row in pose.world_from_base[:3]],
        pose_stamp_ns=pose.stamp_ns,
        pose_age_s=round((now_ns - pose.stamp_ns) / 1e9, 3),
        map_version=None if robot_map is None else robot_map.version,
        map_age_s=None if map_stamp is None else round((now_ns - map_stamp) / 1e9, 3),
        map_frames_through_stamp_ns=bus.maps.frames_through_ns(robot_id),
        object_count=None if registry is None else len(registry.objects),
        description_disagreement=disagreement(robot_id, descriptions_of(entries, robot_id)),
        services_alive=sorted({s.name for s in services if s.alive and s.robot_id in (robot_id, "*")}),
    )


@router.get("/v1/robots", response_model=list[RobotOut])
def read_robots(bus: BusDep, principal: PrincipalDep) -> list[RobotOut]:
    """Every robot that has published a pose (and the token may see), with its map, registry and services."""
    entries = bus.services()  # one bus query for every robot's row
    return [robot_out(bus, robot_id, entries) for robot_id in sorted(bus.robots()) if principal.may_touch(robot_id)]


@router.get("/v1/robots/{robot_id}", response_model=RobotOut)
def read_robot(robot_id: str, bus: BusDep) -> RobotOut:
    require_robot(bus, robot_id)
    return robot_out(bus, robot_id, bus.services())


@router.get("/v1/services", response_model=list[ServiceOut])
def read_services(bus: BusDep, principal: PrincipalDep) -> list[ServiceOut]:
    """Every service instance with a presence token or a status queryable on the bus (those of
    robots the token may not see left out)."""
    return [row for row in service_rows(bus) if row.robot_id == "*" or principal.may_touch(row.robot_id)]
