"""The gateway's FastAPI application: REST under /v1 (OpenAPI docs at /docs), live events,
Prometheus metrics. Everything but /healthz and the dashboard page needs a token (auth.py)."""

from fastapi import Depends, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse

import liftnav
from liftnav.bus import alive_services
from services.gateway import dashboard, events, fleet, goals, maps, metrics, objects, views
from services.gateway.auth import Authorizer, authorize
from services.gateway.bus_client import GatewayBus, ServiceTimeout, ServiceUnavailable
from services.gateway.class_matcher import ClassMatcher
from services.gateway.deps import BusDep
from services.gateway.limits import BodyLimit
from services.gateway.settings import GatewaySettings


def create_app(settings: GatewaySettings, bus: GatewayBus) -> FastAPI:
    app = FastAPI(
        title="LiftNav gateway",
        version=liftnav.__version__,
        description='Semantic goals ("go to the tv") for robots mapped by LiftNav, and their fleet. '
        "Send a token as `Authorization: Bearer <token>`: a read token for GET, a write token for goals.",
    )
    app.state.settings, app.state.bus, app.state.events = settings, bus, bus.events
    app.state.authorizer = Authorizer(settings.grants(), enabled=not settings.auth_disabled)
    app.state.class_matcher = ClassMatcher(enabled=settings.phrase_model)
    app.state.metrics = metrics.GatewayMetrics(bus)
    bus.on_goal = app.state.metrics.observe_goal
    app.state.metrics.install(app)
    for module in (goals, objects, fleet, maps, views, events, metrics):
        app.include_router(module.router, dependencies=[Depends(authorize)])
    app.include_router(dashboard.router)  # the page itself holds no data; it asks with the token it is given
    app.add_middleware(BodyLimit, max_body_bytes=settings.max_body_bytes)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "Content-Type"],
        )

    @app.exception_handler(ServiceUnavailable)  # a service not answering, from any handler
    async def service_unavailable(_request: Request, exc: ServiceUnavailable) -> JSONResponse:
        status_code, detail = unavailable_answer(exc)
        return JSONResponse(status_code=status_code, content={"detail": detail})

    @app.exception_handler(RequestValidationError)
    async def invalid_request(_request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse(status_code=422, content=validation_problem(exc))

    @app.get("/healthz", tags=["health"])
    def healthz(bus: BusDep) -> dict:
        return {"status": "ok", "services_alive": sorted(alive_services(bus.session, timeout_s=0.5))}

    return app


def unavailable_answer(exc: ServiceUnavailable) -> tuple[int, str]:
    """(HTTP status, sentence) for a service that did not answer: 504 on the bus but too slow, 503
    not on it (REST's answer, and the bus's goal asks', goal_asks.py)."""
    if isinstance(exc, ServiceTimeout):
        return 504, f"{exc}; it is on the bus but busy or stuck, try again shortly (a goal: perhaps a nearer one)."
    return 503, f"{exc}; it may be starting or down, try again shortly."


def validation_problem(exc: RequestValidationError) -> dict:
    """A 422 body a client can act on: one sentence in `detail`, each problem in `errors` (the
    offending input left out: it may be megabytes)."""
    errors = [
        {"loc": [str(p) for p in e.get("loc", ())], "msg": e.get("msg", ""), "type": e.get("type", "")}
        for e in exc.errors()
    ]
    places = [".".join(p for p in e["loc"] if p != "body") or "the body" for e in errors]
    problems = "; ".join(f"{place}: {e['msg']}" for place, e in zip(places[:5], errors))
    more = f" (and {len(errors) - 5} more)" if len(errors) > 5 else ""
    return {"detail": f"the request is invalid: {problems}{more}.", "errors": errors}
