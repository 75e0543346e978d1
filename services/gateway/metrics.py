"""Prometheus metrics at /metrics: REST request counts and latencies (by route template), plan
times and outcomes as the planner reports them, and the gateway's bus message counters."""

import time

from fastapi import APIRouter, FastAPI, Request, Response
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, Counter, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily

from liftnav.goal_record import GoalRecord
from services.gateway.bus_client import GatewayBus

LATENCY_BUCKETS_S = (0.005, 0.01, 0.025, 0.05, 0.1, 0.15, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0)


class _BusCollector:
    def __init__(self, bus: GatewayBus) -> None:
        self.bus = bus

    def collect(self):
        counts = self.bus.counters.as_dict()
        services = self.bus.services(timeout_s=0.5)
        for name, help_text in (("received", "messages decoded"), ("dropped", "malformed messages dropped")):
            family = CounterMetricFamily(f"liftnav_gateway_bus_{name}", f"Bus {help_text}, by key", labels=["key"])
            for key, value in counts[name].items():
                family.add_metric([key], value)
            yield family
            # Every service's own counters, from its status query.
            family = CounterMetricFamily(
                f"liftnav_service_messages_{name}", f"Bus {help_text} by each service", labels=["service", "instance"]
            )
            for entry in services:
                total = sum(entry.get("status", {}).get(name, {}).values())
                family.add_metric([entry["service"], entry["instance"]], total)
            yield family


class GatewayMetrics:
    def __init__(self, bus: GatewayBus) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "liftnav_gateway_requests", "REST requests", ["method", "route", "status"], registry=self.registry
        )
        self.latency = Histogram(
            "liftnav_gateway_request_seconds",
            "REST request latency",
            ["method", "route"],
            buckets=LATENCY_BUCKETS_S,
            registry=self.registry,
        )
        self.plans = Histogram(
            "liftnav_plan_seconds",
            "Planning time the planner reports, by planner and outcome",
            ["planner", "outcome"],
            buckets=LATENCY_BUCKETS_S,
            registry=self.registry,
        )
        self.registry.register(_BusCollector(bus))
        self._plans_seen: dict[str, tuple[float | None, int]] = {}  # goal id -> its last plan (time, replans)

    def observe_goal(self, record: GoalRecord) -> None:
        """A goal record from the navigator: a plan it has not shown before is observed (its
        planner, outcome and planning time)."""
        if record.planning_time_ms is None or record.planner is None:
            return
        plan = (record.planning_time_ms, record.replans)
        if self._plans_seen.get(record.goal_id) == plan:
            return
        self._plans_seen[record.goal_id] = plan
        while len(self._plans_seen) > 10_000:
            self._plans_seen.pop(next(iter(self._plans_seen)))
        outcome = "succeeded" if record.verified else (record.reason or "failed")
        self.plans.labels(record.planner, outcome).observe(record.planning_time_ms / 1000)

    def install(self, app: FastAPI) -> None:
        @app.middleware("http")
        async def measure(request: Request, call_next):
            started = time.perf_counter()
            response = await call_next(request)
            route = request.scope.get("route")
            template = getattr(route, "path", "unmatched")
            if template != "/v1/events":  # a stream: its duration is no latency
                self.latency.labels(request.method, template).observe(time.perf_counter() - started)
            self.requests.labels(request.method, template, str(response.status_code)).inc()
            return response


router = APIRouter(tags=["health"])


@router.get("/metrics", response_class=Response)
def read_metrics(request: Request) -> Response:
    """Prometheus text exposition."""
    return Response(generate_latest(request.app.state.metrics.registry), media_type=CONTENT_TYPE_LATEST)
