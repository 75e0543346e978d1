"""FastAPI dependencies: the bus client and settings, injectable for tests."""

from typing import Annotated

from fastapi import Depends, HTTPException, Request

from services.gateway.bus_client import GatewayBus
from services.gateway.settings import GatewaySettings


def get_bus(request: Request) -> GatewayBus:
    return request.app.state.bus


def get_settings(request: Request) -> GatewaySettings:
    return request.app.state.settings


BusDep = Annotated[GatewayBus, Depends(get_bus)]
SettingsDep = Annotated[GatewaySettings, Depends(get_settings)]


def require_robot(bus: GatewayBus, robot_id: str) -> None:
    robots = bus.robots()
    if robot_id not in robots:
        known = ", ".join(sorted(robots)) or "none yet"
        raise HTTPException(404, f"robot {robot_id!r} is unknown: it has published no pose. Known robots: {known}.")
