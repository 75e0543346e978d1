"""The gateway's FastAPI application: REST under /v1, OpenAPI docs at /docs."""

from fastapi import FastAPI

import liftnav
from liftnav.bus import alive_services
from services.gateway import goals, objects
from services.gateway.bus_client import GatewayBus
from services.gateway.deps import BusDep
from services.gateway.goal_store import GoalStore
from services.gateway.schemas import RobotOut
from services.gateway.settings import GatewaySettings


def create_app(settings: GatewaySettings, bus: GatewayBus) -> FastAPI:
    app = FastAPI(
        title="LiftNav gateway",
        version=liftnav.__version__,
        description='Semantic goals ("go to the tv") for robots mapped by LiftNav.',
    )
    app.state.settings, app.state.bus, app.state.goals = settings, bus, GoalStore()
    app.include_router(goals.router)
    app.include_router(objects.router)

    @app.get("/v1/robots", response_model=list[RobotOut], tags=["robots"])
    def read_robots(bus: BusDep) -> list[RobotOut]:
        return [
            RobotOut(
                robot_id=robot_id, position=[row[3] for row in pose.world_from_base[:3]], pose_stamp_ns=pose.stamp_ns
            )
            for robot_id, pose in sorted(bus.robots().items())
        ]

    @app.get("/healthz", tags=["health"])
    def healthz(bus: BusDep) -> dict:
        return {"status": "ok", "services_alive": sorted(alive_services(bus.session, timeout_s=0.5))}

    return app
