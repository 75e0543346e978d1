"""Gateway wiring: the bus client and the REST app, served by uvicorn until stopped."""

import errno
import logging
import socket
import threading
import time

import uvicorn
import zenoh

from liftnav.bus import declare_presence, declare_status
from liftnav.service_runtime import Unusable
from services.gateway.app import create_app
from services.gateway.bus_client import GatewayBus
from services.gateway.events import EventHub
from services.gateway.goal_asks import GoalAsks
from services.gateway.settings import GatewaySettings

log = logging.getLogger(__name__)


class GatewayService:
    def __init__(self, settings: GatewaySettings, session: zenoh.Session) -> None:
        self.settings = settings
        self.session = session

    def run(self, stop: threading.Event) -> None:
        bus = GatewayBus(
            self.session,
            plan_timeout_s=self.settings.plan_timeout_s,
            registry_timeout_s=self.settings.registry_timeout_s,
            view_timeout_s=self.settings.view_timeout_s,
            navigate_timeout_s=self.settings.navigate_timeout_s,
            events=EventHub(),
        )
        try:
            app = create_app(self.settings, bus)
        except ValueError as exc:  # no tokens, an unreadable tokens file
            bus.close()
            raise Unusable(f"cannot serve: {exc}") from None
        if self.settings.auth_disabled:
            log.warning("GATEWAY_AUTH_DISABLED: every request is served without a token")
        server = uvicorn.Server(
            uvicorn.Config(app, host=self.settings.host, port=self.settings.port, log_level="warning")
        )
        # Served from a thread so this process's own signal handling (the stop event) stays in charge.
        thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
        thread.start()
        while not server.started:
            if not thread.is_alive():
                bus.close()
                raise Unusable(_why_not_served(self.settings.host, self.settings.port))
            time.sleep(0.05)
        asks = GoalAsks(self.session, bus, app.state.class_matcher, bus.counters)  # the ROS 2 bridge's goals
        token = declare_presence(self.session, "gateway")
        status = declare_status(
            self.session, "gateway", lambda: {"robot_id": "*", "device": "CPU", **bus.counters.as_dict()}
        )
        log.info("gateway serving http://%s:%d", self.settings.host, self.settings.port)
        try:
            while not stop.wait(0.2) and thread.is_alive():
                pass
        finally:
            server.should_exit = True
            thread.join(timeout=5)
            token.undeclare()
            status.undeclare()
            asks.close()
            bus.close()


def _why_not_served(host: str, port: int) -> str:
    """The sentence for an HTTP server that did not start (uvicorn logs the error and ends its thread)."""
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn binds
        try:
            probe.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                return (f"port {port} on {host} is in use by another program: stop it, or choose another port "
                        "(GATEWAY_PORT; liftnav up --port)")  # fmt: skip
            return f"it cannot listen on {host}:{port} ({exc.strerror}): change GATEWAY_HOST or GATEWAY_PORT"
    return f"the HTTP server did not start on {host}:{port} (uvicorn's error is above)"
