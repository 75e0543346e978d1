"""The gateway's FastAPI application: REST under /v1 (OpenAPI docs at /docs), live events,
Prometheus metrics."""

from fastapi import FastAPI

import liftnav
from liftnav.bus import alive_services
from services.gateway import dashboard, events, fleet, goals, maps, metrics, objects
from services.gateway.bus_client import GatewayBus
from services.gateway.deps import BusDep
from services.gateway.goal_store import GoalStore
from services.gateway.settings import GatewaySettings


def create_app(settings: GatewaySettings, bus: GatewayBus) -> FastAPI:
    app = FastAPI(
        title="LiftNav gateway",
        version=liftnav.__version__,
        description='Semantic goals ("go to the tv") for robots mapped by LiftNav, and their fleet.',
    )
    app.state.settings, app.state.bus, app.state.events = settings, bus, bus.events
    app.state.goals = GoalStore(on_change=lambda goal: bus.events.publish("goal", goal.model_dump()))
    app.state.metrics = metrics.GatewayMetrics(bus)
    app.state.metrics.install(app)
    for module in (goals, objects, fleet, maps, events, metrics, dashboard):
        app.include_router(module.router)

    @app.get("/healthz", tags=["health"])
    def healthz(bus: BusDep) -> dict:
        return {"status": "ok", "services_alive": sorted(alive_services(bus.session, timeout_s=0.5))}

    return app
